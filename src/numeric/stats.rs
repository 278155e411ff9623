//! Order statistics shared by the crate, over statrs: the median (mean of the two middle values
//! for an even count) and the upper median (element `len/2` in order: a value of the data, for
//! pixel and residual samples where an average of two would be a value no sample has).
//! Both take finite samples (statrs returns NaN for a sample containing NaN) and return NaN for
//! an empty one.

use statrs::statistics::{Data, OrderStatistics};

/// The median of `v` (mean of the two middle values for an even count); reorders `v`.
pub fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    Data::new(v).median()
}

/// The upper median of `v`: element `len/2` in ascending order (a selection, not a sort);
/// reorders `v`.
pub fn upper_median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let n = v.len();
    Data::new(v).order_statistic(n / 2 + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_of_odd_even_and_empty_samples() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(upper_median(&mut [4.0, 1.0, 3.0, 2.0]), 3.0);
        assert_eq!(upper_median(&mut [5.0, 1.0, 3.0]), 3.0);
        assert_eq!(upper_median(&mut [7.0]), 7.0);
        assert_eq!(median(&mut [7.0]), 7.0);
        assert!(median(&mut []).is_nan() && upper_median(&mut []).is_nan());
    }
}
