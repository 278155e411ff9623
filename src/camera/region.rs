//! The part of the image a calibration observed: the union of the convex hulls of each kept
//! view's points. Differences between models and projection uncertainties matter there (and
//! where the bench pattern will be); outside it a model is extrapolated.

use nalgebra::Point2;

/// Union of convex polygons (pixel coordinates, counter-clockwise in the image's axes).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ObservedRegion {
    /// One convex hull per kept view (px, counter-clockwise).
    pub hulls: Vec<Vec<Point2<f64>>>,
}

/// Convex hull (Andrew's monotone chain); fewer than 3 distinct points give what there is.
pub fn convex_hull(points: &[Point2<f64>]) -> Vec<Point2<f64>> {
    let mut p: Vec<Point2<f64>> = points
        .iter()
        .copied()
        .filter(|q| q.x.is_finite() && q.y.is_finite())
        .collect();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let mut lower: Vec<Point2<f64>> = Vec::new();
    for q in &p {
        while lower.len() >= 2 && cross(&lower[lower.len() - 2], &lower[lower.len() - 1], q) <= 0.0
        {
            lower.pop();
        }
        lower.push(*q);
    }
    let mut upper: Vec<Point2<f64>> = Vec::new();
    for q in p.iter().rev() {
        while upper.len() >= 2 && cross(&upper[upper.len() - 2], &upper[upper.len() - 1], q) <= 0.0
        {
            upper.pop();
        }
        upper.push(*q);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

fn inside_convex(h: &[Point2<f64>], q: Point2<f64>) -> bool {
    if h.len() < 3 {
        return false;
    }
    (0..h.len()).all(|i| {
        let (a, b) = (h[i], h[(i + 1) % h.len()]);
        (b.x - a.x) * (q.y - a.y) - (b.y - a.y) * (q.x - a.x) >= 0.0
    })
}

impl ObservedRegion {
    /// One hull per view from each view's points.
    pub fn from_views(views: impl IntoIterator<Item = Vec<Point2<f64>>>) -> ObservedRegion {
        ObservedRegion {
            hulls: views
                .into_iter()
                .map(|v| convex_hull(&v))
                .filter(|h| h.len() >= 3)
                .collect(),
        }
    }

    /// True when `q` lies in (or on the edge of) any view's hull.
    pub fn contains(&self, q: Point2<f64>) -> bool {
        self.hulls.iter().any(|h| inside_convex(h, q))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_and_containment() {
        let sq: Vec<Point2<f64>> = (0..5)
            .flat_map(|i| (0..4).map(move |j| Point2::new(i as f64 * 10.0, j as f64 * 10.0)))
            .collect();
        let h = convex_hull(&sq);
        assert_eq!(h.len(), 4, "{h:?}");
        let r = ObservedRegion::from_views([sq, vec![Point2::new(100.0, 100.0); 3]]);
        assert_eq!(r.hulls.len(), 1, "a degenerate view adds no area");
        assert!(r.contains(Point2::new(20.0, 15.0)));
        assert!(r.contains(Point2::new(40.0, 30.0)), "corner point");
        assert!(!r.contains(Point2::new(41.0, 15.0)));
        assert!(!r.contains(Point2::new(100.0, 100.0)));
    }
}
