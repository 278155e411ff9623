//! Gauss–Legendre quadrature rules on an interval.
//!
//! A rule of order `n` integrates polynomials up to degree `2n − 1` exactly on `[a, b]`.

use std::f64::consts::PI;

/// Nodes and weights of an `n`-point Gauss–Legendre rule on `[-1, 1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussLegendre {
    nodes: Vec<f64>,
    weights: Vec<f64>,
}

impl GaussLegendre {
    /// Builds the `order`-point rule (`order ≥ 1`). Nodes are computed by Newton's method on the
    /// Legendre recurrence to machine precision, sorted ascending.
    pub fn new(order: usize) -> Self {
        let n = order.max(1);
        let mut nodes = vec![0.0; n];
        let mut weights = vec![0.0; n];
        let m = n.div_ceil(2);
        for i in 0..m {
            // Tricomi's initial guess for the i-th root (descending from +1).
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (p, d) = legendre_and_derivative(n, x);
                dp = d;
                let dx = p / d;
                x -= dx;
                if dx.abs() <= 1e-16 * x.abs().max(1.0) {
                    break;
                }
            }
            let (_, d) = legendre_and_derivative(n, x);
            if d.is_finite() {
                dp = d;
            }
            let w = 2.0 / ((1.0 - x * x) * dp * dp);
            nodes[i] = -x;
            nodes[n - 1 - i] = x;
            weights[i] = w;
            weights[n - 1 - i] = w;
        }
        if n % 2 == 1 {
            nodes[n / 2] = 0.0;
        }
        GaussLegendre { nodes, weights }
    }

    /// The `order`-point rule, computed once per order and shared (a process-wide cache for the
    /// orders the models use repeatedly).
    pub fn cached(order: usize) -> std::sync::Arc<GaussLegendre> {
        use std::collections::HashMap;
        use std::sync::{Arc, Mutex, OnceLock};
        static CACHE: OnceLock<Mutex<HashMap<usize, Arc<GaussLegendre>>>> = OnceLock::new();
        let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
        let mut map = match cache.lock() {
            Ok(m) => m,
            Err(poisoned) => poisoned.into_inner(),
        };
        map.entry(order)
            .or_insert_with(|| Arc::new(GaussLegendre::new(order)))
            .clone()
    }

    /// Number of points.
    pub fn order(&self) -> usize {
        self.nodes.len()
    }

    /// Nodes and weights mapped onto `[a, b]` (weights include the Jacobian `(b − a)/2`).
    pub fn on_interval(&self, a: f64, b: f64) -> Vec<(f64, f64)> {
        let half = 0.5 * (b - a);
        let mid = 0.5 * (b + a);
        self.nodes
            .iter()
            .zip(&self.weights)
            .map(|(&x, &w)| (mid + half * x, half * w))
            .collect()
    }

    /// ∫ₐᵇ f(x) dx by this rule.
    pub fn integrate(&self, a: f64, b: f64, mut f: impl FnMut(f64) -> f64) -> f64 {
        let half = 0.5 * (b - a);
        let mid = 0.5 * (b + a);
        half * self
            .nodes
            .iter()
            .zip(&self.weights)
            .map(|(&x, &w)| w * f(mid + half * x))
            .sum::<f64>()
    }
}

/// `(Pₙ(x), Pₙ'(x))` by the three-term recurrence.
fn legendre_and_derivative(n: usize, x: f64) -> (f64, f64) {
    let mut p0 = 1.0;
    let mut p1 = x;
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    let d = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Abramowitz & Stegun Table 25.4, n = 5: nodes 0, ±0.538469310105683, ±0.906179845938664
    /// with weights 0.568888888888889, 0.478628670499366, 0.236926885056189 (15 digits).
    #[test]
    fn five_point_rule_matches_abramowitz_stegun() {
        let r = GaussLegendre::new(5);
        let expect_x = [
            -0.906179845938664,
            -0.538469310105683,
            0.0,
            0.538469310105683,
            0.906179845938664,
        ];
        let expect_w = [
            0.236926885056189,
            0.478628670499366,
            0.568888888888889,
            0.478628670499366,
            0.236926885056189,
        ];
        for i in 0..5 {
            assert!(
                (r.nodes[i] - expect_x[i]).abs() < 1e-14,
                "node {i}: {}",
                r.nodes[i]
            );
            assert!(
                (r.weights[i] - expect_w[i]).abs() < 1e-14,
                "weight {i}: {}",
                r.weights[i]
            );
        }
    }

    #[test]
    fn integrates_polynomials_exactly_up_to_degree_2n_minus_1() {
        for n in 1..=40 {
            let r = GaussLegendre::new(n);
            let deg = 2 * n - 1;
            let got = r.integrate(0.0, 2.0, |x| x.powi(deg as i32));
            let exact = 2f64.powi(deg as i32 + 1) / (deg as f64 + 1.0);
            assert!(
                (got - exact).abs() <= 1e-12 * exact,
                "n={n}: {got} vs {exact}"
            );
            let wsum: f64 = r.weights.iter().sum();
            assert!((wsum - 2.0).abs() < 1e-13, "n={n}: weight sum {wsum}");
        }
    }

    #[test]
    fn converges_exponentially_on_smooth_integrand() {
        let exact = 1.0 - (-1f64).exp(); // ∫₀¹ e^{-x} dx
        let got = GaussLegendre::new(10).integrate(0.0, 1.0, |x| (-x).exp());
        assert!((got - exact).abs() < 1e-15);
    }
}
