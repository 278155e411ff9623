//! Algebraic circle fits (Kåsa, Taubin, Hyper) in the normalised algebraic form.

use super::{FitError, Method};
use nalgebra::{DMatrix, Matrix4, Point2, SymmetricEigen, Vector2, Vector3, Vector4};

/// A circle (or a straight line, its κ = 0 limit) in the algebraic form
/// `A·(x² + y²) + B·x + C·y + D = 0`, normalised so that `B² + C² − 4AD = 1`, in coordinates
/// relative to `origin` (the data centroid). In this form the curvature is `κ = 2|A|` and the
/// signed distance of a point is `2P / (1 + √(1 + 4AP))` with `P` the left-hand side (Chernov
/// 2010, Sec. 8.9; Karimäki 1991), both finite for a line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    /// The point the coefficients are relative to (mm; the data centroid for a fit).
    pub origin: Point2<f64>,
    /// (A, B, C, D), normalised.
    pub coeffs: Vector4<f64>,
}

impl Circle {
    /// Builds from unnormalised coefficients; `None` if they describe no real circle or line.
    pub fn from_coeffs(origin: Point2<f64>, c: Vector4<f64>) -> Option<Circle> {
        let q = c[1] * c[1] + c[2] * c[2] - 4.0 * c[0] * c[3];
        if !q.is_finite() || q <= 0.0 {
            return None;
        }
        let coeffs = c / q.sqrt();
        coeffs
            .iter()
            .all(|v| v.is_finite())
            .then_some(Circle { origin, coeffs })
    }

    /// From a centre and radius (mm).
    pub fn from_centre_radius(centre: Point2<f64>, radius_mm: f64) -> Circle {
        // (x−a)² + (y−b)² − R² = 0 scaled by 1/(2R), relative to origin = centre.
        let s = 1.0 / (2.0 * radius_mm);
        Circle {
            origin: centre,
            coeffs: Vector4::new(s, 0.0, 0.0, -s * radius_mm * radius_mm),
        }
    }

    /// Curvature κ = 1/R (1/mm), 0 for a line.
    pub fn curvature_per_mm(&self) -> f64 {
        2.0 * self.coeffs[0].abs()
    }

    /// Radius R (mm); +∞ for a line.
    pub fn radius_mm(&self) -> f64 {
        1.0 / self.curvature_per_mm()
    }

    /// The centre, `None` for a line (κ = 0).
    pub fn centre(&self) -> Option<Point2<f64>> {
        let a = self.coeffs[0];
        (a != 0.0).then(|| {
            self.origin + Vector2::new(-self.coeffs[1] / (2.0 * a), -self.coeffs[2] / (2.0 * a))
        })
    }

    fn p_value(&self, p: &Point2<f64>) -> f64 {
        let d = p - self.origin;
        let [a, b, c, dd] = [
            self.coeffs[0],
            self.coeffs[1],
            self.coeffs[2],
            self.coeffs[3],
        ];
        a * d.norm_squared() + b * d.x + c * d.y + dd
    }

    /// Signed orthogonal distance of `p` from the curve (mm).
    pub fn distance(&self, p: &Point2<f64>) -> f64 {
        let pv = self.p_value(p);
        let q = (1.0 + 4.0 * self.coeffs[0] * pv).max(0.0).sqrt();
        2.0 * pv / (1.0 + q)
    }

    /// Root-mean-square orthogonal distance of `points` (mm).
    pub fn rms_mm(&self, points: &[Point2<f64>]) -> f64 {
        if points.is_empty() {
            return 0.0;
        }
        (points.iter().map(|p| self.distance(p).powi(2)).sum::<f64>() / points.len() as f64).sqrt()
    }

    /// The point of the curve nearest the origin, and the unit tangent there.
    /// In the normalised form with the origin at the data centroid these are finite for lines.
    pub fn foot_and_tangent(&self) -> (Point2<f64>, Vector2<f64>) {
        let [a, b, c, d] = [
            self.coeffs[0],
            self.coeffs[1],
            self.coeffs[2],
            self.coeffs[3],
        ];
        // Karimäki: 1 + κ·dca = √(B² + C²) = √(1 + 4AD), dca = 2D / (1 + √(1 + 4AD)).
        let s = (1.0 + 4.0 * a * d).max(0.0).sqrt();
        let dca = 2.0 * d / (1.0 + s);
        let n = Vector2::new(b, c) / (b * b + c * c).sqrt().max(f64::MIN_POSITIVE);
        // Gradient of P at the origin is (B, C): the foot lies along −n at distance dca.
        let foot = self.origin - n * dca;
        (foot, Vector2::new(-n.y, n.x))
    }

    /// The point of the curve at arc coordinate `s` ([`Circle::arc_coordinate_mm`]) and the
    /// unit tangent there, pointing toward increasing `s`.
    pub fn point_and_tangent_at(&self, s: f64) -> (Point2<f64>, Vector2<f64>) {
        let (foot, t) = self.foot_and_tangent();
        match self.centre() {
            Some(c) if self.curvature_per_mm() > 1e-12 => {
                let r0 = foot - c;
                let sign = if r0.x * t.y - r0.y * t.x >= 0.0 {
                    1.0
                } else {
                    -1.0
                };
                let (sa, ca) = (sign * s * self.curvature_per_mm()).sin_cos();
                let rot = |v: Vector2<f64>| Vector2::new(ca * v.x - sa * v.y, sa * v.x + ca * v.y);
                (c + rot(r0), rot(t))
            }
            _ => (foot + t * s, t),
        }
    }

    /// Position of the projection of `p` along the curve, as an arc length (mm) from the
    /// foot point [`Circle::foot_and_tangent`]; for κ = 0 the projection onto the line.
    pub fn arc_coordinate_mm(&self, p: &Point2<f64>) -> f64 {
        self.arc_coordinates().at_mm(p)
    }

    /// [`Circle::arc_coordinate_mm`] with the foot, tangent, centre and orientation computed
    /// once, for many points (the same arithmetic, so the same values).
    pub fn arc_coordinates(&self) -> ArcCoordinates {
        let (foot, t) = self.foot_and_tangent();
        match self.centre() {
            Some(c) if self.curvature_per_mm() > 1e-12 => {
                let r0 = foot - c;
                // Orient so that positive angles run along +t.
                let sign = if (r0.x * t.y - r0.y * t.x) >= 0.0 {
                    1.0
                } else {
                    -1.0
                };
                ArcCoordinates::Arc {
                    centre: c,
                    r0,
                    sign,
                    radius_mm: self.radius_mm(),
                }
            }
            _ => ArcCoordinates::Line { foot, tangent: t },
        }
    }
}

/// Arc coordinates along one circle ([`Circle::arc_coordinates`]).
#[derive(Debug, Clone, Copy)]
pub enum ArcCoordinates {
    /// A circle: its centre, the foot point's offset from it, the orientation and the radius.
    Arc {
        /// Centre (mm).
        centre: Point2<f64>,
        /// Foot point − centre (mm).
        r0: Vector2<f64>,
        /// +1 when positive angles run along the foot's tangent, else −1.
        sign: f64,
        /// Radius (mm).
        radius_mm: f64,
    },
    /// A line (κ = 0): its foot point and unit tangent.
    Line {
        /// The foot point (mm).
        foot: Point2<f64>,
        /// Unit tangent.
        tangent: Vector2<f64>,
    },
}

impl ArcCoordinates {
    /// The arc coordinate of `p` (mm; [`Circle::arc_coordinate_mm`]).
    #[inline]
    pub fn at_mm(&self, p: &Point2<f64>) -> f64 {
        match *self {
            ArcCoordinates::Arc {
                centre,
                r0,
                sign,
                radius_mm,
            } => {
                let r1 = p - centre;
                let ang = (r0.x * r1.y - r0.y * r1.x).atan2(r0.dot(&r1));
                sign * ang * radius_mm
            }
            ArcCoordinates::Line { foot, tangent } => (p - foot).dot(&tangent),
        }
    }
}

fn check(points: &[Point2<f64>]) -> Result<(Point2<f64>, f64), FitError> {
    const NEEDED: usize = 3;
    if points.len() < NEEDED {
        return Err(FitError::TooFewPoints {
            needed: NEEDED,
            got: points.len(),
        });
    }
    if let Some(index) = points
        .iter()
        .position(|p| !p.x.is_finite() || !p.y.is_finite())
    {
        return Err(FitError::NonFinite { index });
    }
    let n = points.len() as f64;
    let c = points.iter().fold(Vector2::zeros(), |s, p| s + p.coords) / n;
    let spread = points
        .iter()
        .map(|p| (p.coords - c).norm_squared())
        .sum::<f64>()
        / n;
    if spread.is_nan() || spread <= 0.0 {
        return Err(FitError::Degenerate {
            detail: "all points coincide",
        });
    }
    Ok((Point2::from(c), spread.sqrt()))
}

/// Kåsa fit, Eqs 4.1–4.4: least squares of `2hx + 2ky + e = x² + y²`, R² = e + h² + k².
/// The data are shifted to their centroid first (the fit is translation-equivariant, so this
/// only improves conditioning) and the normal equations are solved by SVD.
pub fn kasa(points: &[Point2<f64>]) -> Result<Circle, FitError> {
    let (o, scale) = check(points)?;
    let n = points.len();
    let mut m = DMatrix::zeros(n, 3);
    let mut rhs = nalgebra::DVector::zeros(n);
    for (i, p) in points.iter().enumerate() {
        let (x, y) = ((p.x - o.x) / scale, (p.y - o.y) / scale);
        m[(i, 0)] = 2.0 * x;
        m[(i, 1)] = 2.0 * y;
        m[(i, 2)] = 1.0;
        rhs[i] = x * x + y * y;
    }
    // Eq 4.4, [h k e]ᵀ = pinv([2x 2y 1])·(x² + y²).
    let svd = m.svd(true, true);
    if svd.singular_values.min() < 1e-10 * svd.singular_values.max() {
        // Collinear points: Eq 4.4 has no solution (R = ∞); the limit is the line.
        return Ok(line(points, o));
    }
    let sol = svd.solve(&rhs, 1e-13).map_err(|_| FitError::Degenerate {
        detail: "SVD failed",
    })?;
    let (h, k, e) = (sol[0], sol[1], sol[2]);
    // In algebraic form: x² + y² − 2hx − 2ky − e = 0; back to mm by the scale.
    let c = Vector4::new(1.0 / scale, -2.0 * h, -2.0 * k, -e * scale);
    Circle::from_coeffs(o, c).ok_or(FitError::Degenerate {
        detail: "Kåsa gave no real circle",
    })
}

/// Total-least-squares line through the centroid `o`, as a circle of zero curvature.
fn line(points: &[Point2<f64>], o: Point2<f64>) -> Circle {
    let mut cov = nalgebra::Matrix2::zeros();
    for p in points {
        let d = p - o;
        cov += d * d.transpose();
    }
    let e = SymmetricEigen::new(cov);
    let k = smallest_index(e.eigenvalues.as_slice());
    let n = e.eigenvectors.column(k);
    Circle {
        origin: o,
        coeffs: Vector4::new(0.0, n[0], n[1], 0.0),
    }
}

/// Centred, scaled data and the matrix Z = [z x y 1] used by Taubin and Hyper.
fn design(points: &[Point2<f64>]) -> Result<(Point2<f64>, f64, DMatrix<f64>, f64), FitError> {
    let (o, scale) = check(points)?;
    let n = points.len();
    let mut z = DMatrix::zeros(n, 4);
    let mut zmean = 0.0;
    for (i, p) in points.iter().enumerate() {
        let (x, y) = ((p.x - o.x) / scale, (p.y - o.y) / scale);
        let zz = x * x + y * y;
        z[(i, 0)] = zz;
        z[(i, 1)] = x;
        z[(i, 2)] = y;
        z[(i, 3)] = 1.0;
        zmean += zz;
    }
    Ok((o, scale, z, zmean / n as f64))
}

/// Unscales algebraic coefficients found on data divided by `scale`.
fn unscale(o: Point2<f64>, scale: f64, a: Vector4<f64>) -> Option<Circle> {
    // A z' + B x' + C y' + D with x' = x/s: A/s² z + B/s x + C/s y + D; multiply by s.
    Circle::from_coeffs(o, Vector4::new(a[0] / scale, a[1], a[2], a[3] * scale))
}

/// Taubin fit (Taubin 1991), Chernov's "TaubinSVD": minimise ‖Z·A‖² subject to
/// 4·z̄·A² + B² + C² = 1 on centred data.
pub fn taubin(points: &[Point2<f64>]) -> Result<Circle, FitError> {
    let (o, scale, z, zmean) = design(points)?;
    let n = z.nrows();
    let s = 2.0 * zmean.sqrt();
    let mut m = DMatrix::zeros(n, 3);
    for i in 0..n {
        m[(i, 0)] = (z[(i, 0)] - zmean) / s;
        m[(i, 1)] = z[(i, 1)];
        m[(i, 2)] = z[(i, 2)];
    }
    let svd = m.svd(false, true);
    let vt = svd.v_t.ok_or(FitError::Degenerate {
        detail: "SVD failed",
    })?;
    let k = smallest_index(svd.singular_values.as_slice());
    let v = Vector3::new(vt[(k, 0)], vt[(k, 1)], vt[(k, 2)]);
    let a0 = v[0] / s;
    let a = Vector4::new(a0, v[1], v[2], -zmean * a0);
    unscale(o, scale, a).ok_or(FitError::Degenerate {
        detail: "Taubin gave no real circle",
    })
}

fn smallest_index(s: &[f64]) -> usize {
    s.iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|(i, _)| i)
        .unwrap_or(0)
}

/// Hyper fit (Al-Sharadqah & Chernov 2009, "Error analysis for circle fitting algorithms",
/// Electron. J. Statist. 3), Chernov's "HyperSVD": minimise AᵀMA subject to AᵀNA = 1 with the
/// hyper-accurate constraint N = [[8z̄,0,0,2],[0,1,0,0],[0,0,1,0],[2,0,0,0]] on centred data.
pub fn hyper(points: &[Point2<f64>]) -> Result<Circle, FitError> {
    let (o, scale, z, zmean) = design(points)?;
    let svd = z.clone().svd(false, true);
    let vt = svd.v_t.ok_or(FitError::Degenerate {
        detail: "SVD failed",
    })?;
    let s = &svd.singular_values;
    let smax = s.max();
    let kmin = smallest_index(s.as_slice());
    let a = if s[kmin] < 1e-12 * smax {
        // Exact fit: the null vector.
        Vector4::new(vt[(kmin, 0)], vt[(kmin, 1)], vt[(kmin, 2)], vt[(kmin, 3)])
    } else {
        let v = Matrix4::from_fn(|i, j| vt[(j, i)]);
        let sd = Matrix4::from_diagonal(&Vector4::new(s[0], s[1], s[2], s[3]));
        let y = v * sd * v.transpose();
        let binv = Matrix4::new(
            0.0,
            0.0,
            0.0,
            0.5, //
            0.0,
            1.0,
            0.0,
            0.0, //
            0.0,
            0.0,
            1.0,
            0.0, //
            0.5,
            0.0,
            0.0,
            -2.0 * zmean,
        );
        let sym = y * binv * y;
        let sym = (sym + sym.transpose()) * 0.5;
        let eig = SymmetricEigen::new(sym);
        let mut idx: Vec<usize> = (0..4).collect();
        idx.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
        // The second smallest eigenvalue is the smallest positive one.
        let astar = eig.eigenvectors.column(idx[1]).into_owned();
        y.lu().solve(&astar).ok_or(FitError::Degenerate {
            detail: "Hyper: singular Y",
        })?
    };
    unscale(o, scale, a).ok_or(FitError::Degenerate {
        detail: "Hyper gave no real circle",
    })
}

/// The algebraic fit of `method` (for [`Method::Geometric`], its Hyper start).
pub fn fit_circle(method: Method, points: &[Point2<f64>]) -> Result<Circle, FitError> {
    match method {
        Method::Kasa => kasa(points),
        Method::Taubin => taubin(points),
        Method::Hyper | Method::Geometric => hyper(points),
    }
}
