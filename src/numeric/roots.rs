//! Bracketed scalar root finding (Brent 1973).

use thiserror::Error;

/// Why a bracketed root find failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RootError {
    /// `f(a)` and `f(b)` have the same sign, so `[a, b]` does not bracket a root.
    #[error("interval [{a}, {b}] does not bracket a root: f(a) = {fa}, f(b) = {fb}")]
    NotBracketed {
        /// The interval's lower end.
        a: f64,
        /// The interval's upper end.
        b: f64,
        /// f(a).
        fa: f64,
        /// f(b).
        fb: f64,
    },
    /// The function returned NaN or infinity.
    #[error("function is not finite at x = {x}")]
    NotFinite {
        /// Where f was evaluated.
        x: f64,
    },
    /// The iteration limit was reached before the tolerance.
    #[error("no convergence after {iterations} iterations (bracket width {width})")]
    NoConvergence {
        /// Iterations made (the limit).
        iterations: usize,
        /// Width of the last bracket.
        width: f64,
    },
}

/// Result of a successful root find.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Root {
    /// The root found.
    pub x: f64,
    /// f at the root (0 up to the tolerance).
    pub fx: f64,
    /// Iterations used (0 when an end of the interval is already a root).
    pub iterations: usize,
}

/// Finds `x ∈ [a, b]` with `f(x) = 0` by Brent's method, to an absolute tolerance `xtol` in `x`.
///
/// `f(a)` and `f(b)` must have opposite signs (or one of them be zero).
pub fn brent_root(
    mut f: impl FnMut(f64) -> f64,
    a: f64,
    b: f64,
    xtol: f64,
    max_iter: usize,
) -> Result<Root, RootError> {
    let (mut a, mut b) = (a, b);
    let mut fa = f(a);
    let mut fb = f(b);
    if !fa.is_finite() {
        return Err(RootError::NotFinite { x: a });
    }
    if !fb.is_finite() {
        return Err(RootError::NotFinite { x: b });
    }
    if fa == 0.0 {
        return Ok(Root {
            x: a,
            fx: fa,
            iterations: 0,
        });
    }
    if fb == 0.0 {
        return Ok(Root {
            x: b,
            fx: fb,
            iterations: 0,
        });
    }
    if fa.signum() == fb.signum() {
        return Err(RootError::NotBracketed { a, b, fa, fb });
    }
    let mut c = a;
    let mut fc = fa;
    let mut d = b - a;
    let mut e = d;
    for iter in 1..=max_iter {
        if fb.signum() == fc.signum() {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * xtol;
        let xm = 0.5 * (c - b);
        if xm.abs() <= tol1 || fb == 0.0 {
            return Ok(Root {
                x: b,
                fx: fb,
                iterations: iter,
            });
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * xm * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            }
            p = p.abs();
            let min1 = 3.0 * xm * q - (tol1 * q).abs();
            let min2 = (e * q).abs();
            if 2.0 * p < min1.min(min2) {
                e = d;
                d = p / q;
            } else {
                d = xm;
                e = d;
            }
        } else {
            d = xm;
            e = d;
        }
        a = b;
        fa = fb;
        if d.abs() > tol1 {
            b += d;
        } else {
            b += tol1.copysign(xm);
        }
        fb = f(b);
        if !fb.is_finite() {
            return Err(RootError::NotFinite { x: b });
        }
    }
    Err(RootError::NoConvergence {
        iterations: max_iter,
        width: (c - b).abs(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_cube_root_of_two() {
        let r = brent_root(|x| x * x * x - 2.0, 0.0, 2.0, 1e-14, 100).unwrap();
        assert!((r.x - 2f64.cbrt()).abs() < 1e-13, "{}", r.x);
    }

    #[test]
    fn reports_unbracketed_interval() {
        let e = brent_root(|x| x * x + 1.0, -1.0, 1.0, 1e-12, 100).unwrap_err();
        assert!(matches!(e, RootError::NotBracketed { .. }));
    }

    #[test]
    fn reports_nan() {
        let e = brent_root(
            |x| if x > 0.5 { f64::NAN } else { x - 0.7 },
            0.0,
            1.0,
            1e-12,
            100,
        )
        .unwrap_err();
        assert!(matches!(e, RootError::NotFinite { .. }));
    }

    #[test]
    fn endpoint_root_is_returned() {
        let r = brent_root(|x| x, 0.0, 1.0, 1e-12, 100).unwrap();
        assert_eq!(r.x, 0.0);
    }
}
