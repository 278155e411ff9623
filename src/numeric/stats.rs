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

/// An `f64`'s key in the total order of `f64::total_cmp`: keys compare as integers exactly as
/// the values compare by `total_cmp` (the same bit manipulation `total_cmp` does on both sides
/// of every comparison, done once per value), and [`from_total_key`] inverts it. A selection on
/// the keys (`select_nth_unstable`) finds the same element as one by `total_cmp`, with one
/// integer comparison per step.
#[inline]
pub fn total_key(x: f64) -> i64 {
    let b = x.to_bits() as i64;
    b ^ ((((b >> 63) as u64) >> 1) as i64)
}

/// The value of a [`total_key`].
#[inline]
pub fn from_total_key(k: i64) -> f64 {
    // The transform only flips the low 63 bits of negative numbers: it is its own inverse.
    f64::from_bits((k ^ ((((k >> 63) as u64) >> 1) as i64)) as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn total_keys_order_as_total_cmp_and_invert() {
        let v = [
            -f64::INFINITY,
            -3.5,
            -0.0,
            0.0,
            1e-300,
            2.0,
            f64::INFINITY,
            f64::NAN,
            -f64::NAN,
        ];
        for &a in &v {
            assert_eq!(from_total_key(total_key(a)).to_bits(), a.to_bits());
            for &b in &v {
                assert_eq!(
                    total_key(a).cmp(&total_key(b)),
                    a.total_cmp(&b),
                    "{a} vs {b}"
                );
            }
        }
    }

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
