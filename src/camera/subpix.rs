//! Sub-pixel refinement of checkerboard corners on the pixel grid, without resampling.
//!
//! The estimator is `cornerSubPix`'s (Förstner's): at a saddle point q every image gradient
//! g(p) near it is orthogonal to p − q, so q solves the weighted least-squares system
//! `Σ w(p) g gᵀ · q = Σ w(p) g gᵀ · p`, iterated with the window re-centred on q. OpenCV
//! evaluates that sum on a patch *resampled* bilinearly at q + integer offsets
//! (`getRectSubPix`); bilinear interpolation smooths each sample by an amount that depends on
//! the fractional part of q, asymmetrically, and pulls the estimate towards the pixel grid
//! ("pixel locking"). Measured on analytic, band-limited saddles (erf × erf, blur σ 0.85 px,
//! window 11 × 11) cornerSubPix is off by up to 0.023 px, depending only on where in the pixel
//! the corner lies; on optically blurred renders of random corners, 0.015–0.06 px RMS
//! (windows 11 × 11 to 5 × 5).
//!
//! Here the sums run over the image's own pixels p (integer positions, no interpolation),
//! gradients by central differences, with a weight that is a smooth function of d = |p − q|:
//! 1 out to R − 2 px, then a raised cosine down to 0 at R = h + 1 for half-width h (so pixels
//! enter and leave the window with weight → 0 and the estimate moves continuously with q). For an
//! image that is point-symmetric about the corner (any ideal saddle, however blurred), the
//! sums are Riemann sums of integrals whose solution is exactly the corner; their error is
//! aliasing only. Measured: 3·10⁻⁴ px on the analytic saddles above, 0.005–0.018 px RMS on
//! the optically blurred renders (windows 11 × 11 to 5 × 5); this module's tests assert the
//! saddle case (< 0.01 px, cornerSubPix worse) and two noise-free designed views (108 corners:
//! 0.017 px RMS here, 0.028 px with cornerSubPix, same window and stopping rule).
//!
//! Not the default of `tendon-bench calibrate` (`--refine saddle` selects it): on the real
//! sample photos (`calib/opencv-left`, JPEG) its calibration RMS is 0.2045 px against
//! cornerSubPix's 0.1961 px (not explained; the photos' sharper, JPEG-ringing edges may suit
//! the bilinear smoothing). On the synthetic truth sets (`tests/it/calibrate_synthetic.rs`,
//! `scripts/calib_synth_sweep.sh`, pose seeds 1–10) it keeps the projection error within the
//! 0.1 px target on every seed (0.010–0.077 px RMS), cornerSubPix on 7 of 10 (0.017–0.110 px).
//!
//! Written by hand: neither OpenCV (cornerSubPix, find4QuadCornerSubpix, the SB detector's own
//! corners) nor a maintained Rust crate offers an interpolation-free saddle refinement.
//!
//! # Conventions
//! Pixels as in [`crate::camera`]: (0, 0) is the centre of the top-left pixel.

use image::GrayImage;
use nalgebra::Point2;

/// Stopping rule of [`refine_corners`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineCriteria {
    /// Most iterations per corner.
    pub max_iter: u32,
    /// Stop when a step is shorter than this (px).
    pub eps_px: f64,
}

/// Refines each corner with window half-width `half_window` (pixels within h + 1 of the
/// estimate contribute). A corner whose estimate would move farther than h + 1 from its start,
/// or whose window has no gradient structure (singular system), is returned unchanged.
pub fn refine_corners(
    img: &GrayImage,
    corners: &[Point2<f64>],
    half_window: u32,
    criteria: RefineCriteria,
) -> Vec<Point2<f64>> {
    corners
        .iter()
        .map(|&c| refine_one(img, c, half_window, criteria).unwrap_or(c))
        .collect()
}

/// Width (px) of the window's raised-cosine rim.
const TAPER_PX: f64 = 2.0;

/// Window weight at distance d from the estimate, support radius r: 1 inside r − 2 px, then a
/// raised cosine to 0 at r (smooth, so the sums change continuously as the window moves).
fn weight(d: f64, r: f64) -> f64 {
    let t = TAPER_PX.min(r);
    if d <= r - t {
        1.0
    } else if d >= r {
        0.0
    } else {
        0.5 * (1.0 + (std::f64::consts::PI * (d - (r - t)) / t).cos())
    }
}

fn refine_one(
    img: &GrayImage,
    start: Point2<f64>,
    half_window: u32,
    criteria: RefineCriteria,
) -> Option<Point2<f64>> {
    let (w, h) = (img.width() as i64, img.height() as i64);
    if w < 3 || h < 3 || !start.x.is_finite() || !start.y.is_finite() {
        return None;
    }
    let raw = img.as_raw();
    let at = |x: i64, y: i64| raw[(y * w + x) as usize] as f64;
    let r = half_window as f64 + 1.0;
    let r2 = r * r;
    let mut q = start;
    for _ in 0..criteria.max_iter.max(1) {
        let x0 = ((q.x - r).ceil() as i64).max(1);
        let x1 = ((q.x + r).floor() as i64).min(w - 2);
        let y0 = ((q.y - r).ceil() as i64).max(1);
        let y1 = ((q.y + r).floor() as i64).min(h - 2);
        let (mut a, mut b, mut c, mut bx, mut by) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for y in y0..=y1 {
            let dy = y as f64 - q.y;
            for x in x0..=x1 {
                let dx = x as f64 - q.x;
                let d2 = dx * dx + dy * dy;
                if d2 >= r2 {
                    continue;
                }
                let wt = weight(d2.sqrt(), r);
                let gx = 0.5 * (at(x + 1, y) - at(x - 1, y));
                let gy = 0.5 * (at(x, y + 1) - at(x, y - 1));
                let (gxx, gxy, gyy) = (wt * gx * gx, wt * gx * gy, wt * gy * gy);
                a += gxx;
                b += gxy;
                c += gyy;
                bx += gxx * x as f64 + gxy * y as f64;
                by += gxy * x as f64 + gyy * y as f64;
            }
        }
        let det = a * c - b * b;
        let det_floor = 1e-12 * (a + c) * (a + c);
        if det.is_nan() || det_floor.is_nan() || det <= det_floor {
            return None;
        }
        let next = Point2::new((c * bx - b * by) / det, (a * by - b * bx) / det);
        if (next - start).norm() > r {
            return None;
        }
        let step = (next - q).norm();
        q = next;
        if step < criteria.eps_px {
            break;
        }
    }
    Some(q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use statrs::function::erf::erf;

    /// An ideal saddle, blurred (σ px) and sampled at the pixel centres: erf × erf along two
    /// edge directions through (cx, cy).
    fn saddle(cx: f64, cy: f64, theta: f64, opening: f64, sigma: f64) -> GrayImage {
        let (n1, n2) = (
            (theta.sin(), -theta.cos()),
            ((theta + opening).sin(), -(theta + opening).cos()),
        );
        GrayImage::from_fn(48, 48, |x, y| {
            let (dx, dy) = (x as f64 - cx, y as f64 - cy);
            let s = std::f64::consts::SQRT_2 * sigma;
            let e1 = erf((dx * n1.0 + dy * n1.1) / s);
            let e2 = erf((dx * n2.0 + dy * n2.1) / s);
            image::Luma([(127.5 + 100.0 * e1 * e2).round() as u8])
        })
    }

    /// Corner error bound on the noise-free renders (px RMS).
    const RENDER_TOL_PX: f64 = 0.02;

    /// On ideal saddles at fractional positions across the pixel, the refinement lands within
    /// 0.01 px of the truth (8-bit quantisation included), from a start 0.4 px off; OpenCV's
    /// cornerSubPix on the same images is off by more (pixel locking), which is why this exists.
    #[test]
    fn ideal_saddles_are_found_without_pixel_locking() {
        let crit = RefineCriteria {
            max_iter: 50,
            eps_px: 1e-5,
        };
        let (mut worst, mut worst_cv) = (0.0f64, 0.0f64);
        for (i, frac) in [0.0, 0.15, 0.3, 0.45, 0.6, 0.85].iter().enumerate() {
            let (cx, cy) = (24.0 + frac, 23.7 - 0.5 * frac);
            let img = saddle(cx, cy, 0.2 + 0.3 * i as f64, 1.3, 0.9);
            let start = [Point2::new(cx + 0.3, cy - 0.25)];
            let got = refine_corners(&img, &start, 5, crit)[0];
            worst = worst.max((got - Point2::new(cx, cy)).norm());
            let cv = crate::cv::corner_sub_pix(&img, &start, 5, 50, 1e-10).unwrap()[0];
            worst_cv = worst_cv.max((cv - Point2::new(cx, cy)).norm());
        }
        assert!(worst < 0.01, "worst error {worst} px");
        assert!(
            worst_cv > 2.0 * worst,
            "cornerSubPix {worst_cv} px vs {worst} px"
        );
    }

    /// On rendered views (optical blur σ 0.8 px before pixel integration, no noise; two views
    /// of the designed layout, 108 corners) the refinement from SB's corners is closer to the
    /// truth than cornerSubPix with the same window and stopping rule.
    #[test]
    fn rendered_corners_are_closer_than_cornersubpix() {
        use crate::camera::calibrate::{auto_half_window, min_corner_spacing_px};
        use crate::camera::{BoardGeometry, CameraModel, Distortion};
        use crate::synth::{calibration_views, Checkerboard, Photometric, PoseLayout};
        use crate::synth::{RenderOptions, ViewSetOptions};
        let camera = CameraModel {
            fx_px: 530.0,
            fy_px: 531.5,
            cx_px: 322.0,
            cy_px: 241.0,
            skew_px: 0.0,
            distortion: Distortion {
                k1: -0.28,
                k2: 0.08,
                ..Default::default()
            },
            width_px: 640,
            height_px: 480,
        };
        let board = BoardGeometry::new(9, 6, 25.0).unwrap();
        let opts = ViewSetOptions {
            count: 2,
            layout: PoseLayout::Designed,
            render: RenderOptions { supersampling: 2 },
            photometric: Photometric {
                blur_sigma_px: 0.8,
                ..Default::default()
            },
            seed: 5,
            ..Default::default()
        };
        let views = calibration_views(&camera, &Checkerboard::new(board), &opts).unwrap();
        let crit = RefineCriteria {
            max_iter: 40,
            eps_px: 1e-3,
        };
        let (mut e_saddle, mut e_cv, mut n) = (0.0, 0.0, 0usize);
        for v in &views {
            let sb = crate::cv::find_chessboard_corners_sb(&v.image, (9, 6), false, false)
                .unwrap()
                .expect("board found");
            // SB may number the grid from either end.
            let sb: Vec<_> = if (sb[0] - v.corners_px[0]).norm() < 5.0 {
                sb
            } else {
                sb.into_iter().rev().collect()
            };
            let h = auto_half_window(min_corner_spacing_px(&sb, 9, 6).unwrap());
            let ours = refine_corners(&v.image, &sb, h, crit);
            let cv =
                crate::cv::corner_sub_pix(&v.image, &sb, h, crit.max_iter, crit.eps_px).unwrap();
            for ((a, b), t) in ours.iter().zip(&cv).zip(&v.corners_px) {
                e_saddle += (a - t).norm_squared();
                e_cv += (b - t).norm_squared();
                n += 1;
            }
        }
        let (rs, rc) = ((e_saddle / n as f64).sqrt(), (e_cv / n as f64).sqrt());
        eprintln!("corner error RMS: saddle {rs:.4} px, cornerSubPix {rc:.4} px ({n} corners)");
        assert!(
            rs < RENDER_TOL_PX && rs < rc,
            "saddle {rs} px, cornerSubPix {rc} px"
        );
    }

    #[test]
    fn flat_or_border_windows_return_the_start() {
        let flat = GrayImage::from_pixel(20, 20, image::Luma([90]));
        let p = [Point2::new(10.2, 9.7), Point2::new(-3.0, 5.0)];
        let crit = RefineCriteria {
            max_iter: 10,
            eps_px: 1e-4,
        };
        assert_eq!(refine_corners(&flat, &p, 3, crit), p.to_vec());
    }
}
