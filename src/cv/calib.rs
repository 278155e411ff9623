//! calib3d / imgproc calls for camera calibration: chessboard and circle-grid detection,
//! sub-pixel refinement, `calibrateCameraExtended` and `cv::fisheye::calibrate`, projection with
//! Jacobians (`projectPoints`, `fisheye::projectPoints`), undistortion maps and calibration
//! overlays. Every function takes the lens model from [`CameraModel::distortion`] and calls the
//! matching OpenCV function (`cv::fisheye::*` for [`LensModel::Fisheye`]).

use super::convert::{gray_from_mat, mat_from_gray, mat_from_rgb, rgb_from_mat};
use super::CvError;
use crate::lens::{CameraModel, Distortion, LensModel};
use image::{GrayImage, RgbImage};
use nalgebra::{DMatrix, Matrix3, Point2, Point3, Vector3};
use opencv::calib3d;
use opencv::core::{self, Mat, Point2f, Point3f, Scalar, Size, TermCriteria, Vector};
use opencv::imgproc;
use opencv::prelude::*;

/// Which OpenCV calibration flags to set (plain booleans on this side of the adapter).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CalibFlags {
    /// `CALIB_RATIONAL_MODEL`: 8 distortion coefficients (k₁…k₆, p₁, p₂).
    pub rational: bool,
    /// `CALIB_FIX_ASPECT_RATIO`: fx/fy kept at the guess's ratio (1 without a guess).
    pub fix_aspect_ratio: bool,
    /// `CALIB_ZERO_TANGENT_DIST`: p₁ = p₂ = 0.
    pub zero_tangent: bool,
    /// `CALIB_FIX_PRINCIPAL_POINT`: (cx, cy) kept at the guess (the image centre without one).
    pub fix_principal_point: bool,
    /// `CALIB_FIX_K3`: k₃ = 0 (or the guess's).
    pub fix_k3: bool,
}

impl CalibFlags {
    /// The OpenCV flag word (`CALIB_USE_INTRINSIC_GUESS` is added when a guess is given).
    pub fn bits(&self) -> i32 {
        let mut f = 0;
        for (on, bit) in [
            (self.rational, calib3d::CALIB_RATIONAL_MODEL),
            (self.fix_aspect_ratio, calib3d::CALIB_FIX_ASPECT_RATIO),
            (self.zero_tangent, calib3d::CALIB_ZERO_TANGENT_DIST),
            (self.fix_principal_point, calib3d::CALIB_FIX_PRINCIPAL_POINT),
            (self.fix_k3, calib3d::CALIB_FIX_K3),
        ] {
            if on {
                f |= bit;
            }
        }
        f
    }

    /// Inverse of [`CalibFlags::bits`] for the flags this type knows; the rest are returned.
    pub fn from_bits(bits: i32) -> (CalibFlags, i32) {
        let has = |b: i32| bits & b != 0;
        let f = CalibFlags {
            rational: has(calib3d::CALIB_RATIONAL_MODEL),
            fix_aspect_ratio: has(calib3d::CALIB_FIX_ASPECT_RATIO),
            zero_tangent: has(calib3d::CALIB_ZERO_TANGENT_DIST),
            fix_principal_point: has(calib3d::CALIB_FIX_PRINCIPAL_POINT),
            fix_k3: has(calib3d::CALIB_FIX_K3),
        };
        (f, bits & !f.bits() & !calib3d::CALIB_USE_INTRINSIC_GUESS)
    }
}

fn size(pattern: (u32, u32)) -> Size {
    Size::new(pattern.0 as i32, pattern.1 as i32)
}

fn points_out(v: &Vector<Point2f>) -> Vec<Point2<f64>> {
    v.iter()
        .map(|p| Point2::new(p.x as f64, p.y as f64))
        .collect()
}

fn points_in(p: &[Point2<f64>]) -> Vector<Point2f> {
    p.iter()
        .map(|p| Point2f::new(p.x as f32, p.y as f32))
        .collect()
}

/// `findChessboardCornersSB` with `CALIB_CB_NORMALIZE_IMAGE`, plus `CALIB_CB_EXHAUSTIVE`
/// (more candidate boards, ~10× slower) and `CALIB_CB_ACCURACY` (up-sampled search, ~2.5×
/// slower) when asked. Corners are sub-pixel already; `None` when the board is not found.
/// `pattern` = inner (cols, rows).
pub fn find_chessboard_corners_sb(
    img: &GrayImage,
    pattern: (u32, u32),
    exhaustive: bool,
    accuracy: bool,
) -> Result<Option<Vec<Point2<f64>>>, CvError> {
    let m = mat_from_gray(img)?;
    let mut corners = Vector::<Point2f>::new();
    let mut flags = calib3d::CALIB_CB_NORMALIZE_IMAGE;
    if exhaustive {
        flags |= calib3d::CALIB_CB_EXHAUSTIVE;
    }
    if accuracy {
        flags |= calib3d::CALIB_CB_ACCURACY;
    }
    super::fresh_rng();
    let found = calib3d::find_chessboard_corners_sb(&m, size(pattern), &mut corners, flags)
        .map_err(CvError::wrap("findChessboardCornersSB"))?;
    Ok(found.then(|| points_out(&corners)))
}

/// Classic `findChessboardCorners` with OpenCV's default flags
/// (`CALIB_CB_ADAPTIVE_THRESH | CALIB_CB_NORMALIZE_IMAGE`), plus `CALIB_CB_FAST_CHECK` when
/// `fast_check` (a quick test for chessboard-like corners that returns at once on images without
/// a board, where the full search can take seconds); corners are pixel-level, refine them with
/// [`corner_sub_pix`]. `None` when the board is not found.
pub fn find_chessboard_corners(
    img: &GrayImage,
    pattern: (u32, u32),
    fast_check: bool,
) -> Result<Option<Vec<Point2<f64>>>, CvError> {
    let m = mat_from_gray(img)?;
    let mut corners = Vector::<Point2f>::new();
    let mut flags = calib3d::CALIB_CB_ADAPTIVE_THRESH | calib3d::CALIB_CB_NORMALIZE_IMAGE;
    if fast_check {
        flags |= calib3d::CALIB_CB_FAST_CHECK;
    }
    let found = calib3d::find_chessboard_corners(&m, size(pattern), &mut corners, flags)
        .map_err(CvError::wrap("findChessboardCorners"))?;
    Ok(found.then(|| points_out(&corners)))
}

/// `findCirclesGrid` with OpenCV's default blob detector: `CALIB_CB_SYMMETRIC_GRID` or
/// `CALIB_CB_ASYMMETRIC_GRID`. `pattern` is OpenCV's patternSize (circles per row, rows). The
/// centres are OpenCV's own (blob centroids), in its order; `None` when the grid is not found.
pub fn find_circles_grid(
    img: &GrayImage,
    pattern: (u32, u32),
    symmetric: bool,
) -> Result<Option<Vec<Point2<f64>>>, CvError> {
    let m = mat_from_gray(img)?;
    let mut centres = Vector::<Point2f>::new();
    let flags = if symmetric {
        calib3d::CALIB_CB_SYMMETRIC_GRID
    } else {
        calib3d::CALIB_CB_ASYMMETRIC_GRID
    };
    let blobs: core::Ptr<opencv::features2d::Feature2D> =
        opencv::features2d::SimpleBlobDetector::create_def()
            .map_err(CvError::wrap("SimpleBlobDetector::create"))?
            .into();
    // Its basis search clusters with k-means seeded from the thread's RNG.
    super::fresh_rng();
    let found = calib3d::find_circles_grid(&m, size(pattern), &mut centres, flags, Some(&blobs))
        .map_err(CvError::wrap("findCirclesGrid"))?;
    Ok(found.then(|| points_out(&centres)))
}

/// `cornerSubPix` with window `(2·half_window + 1)²`, no zero zone, and criteria
/// `EPS + COUNT` (`max_iter`, `eps_px`) — OpenCV's test uses half_window 5, 30, 0.1.
pub fn corner_sub_pix(
    img: &GrayImage,
    corners: &[Point2<f64>],
    half_window: u32,
    max_iter: u32,
    eps_px: f64,
) -> Result<Vec<Point2<f64>>, CvError> {
    let m = mat_from_gray(img)?;
    let mut c = points_in(corners);
    let crit = TermCriteria::new(
        core::TermCriteria_EPS + core::TermCriteria_COUNT,
        max_iter as i32,
        eps_px,
    )
    .map_err(CvError::wrap("TermCriteria"))?;
    let w = half_window as i32;
    imgproc::corner_sub_pix(&m, &mut c, Size::new(w, w), Size::new(-1, -1), crit)
        .map_err(CvError::wrap("cornerSubPix"))?;
    Ok(points_out(&c))
}

/// What `calibrateCameraExtended` returns, in plain types.
#[derive(Debug, Clone, PartialEq)]
pub struct CvCalibration {
    /// OpenCV's overall RMS reprojection error (px).
    pub rms_px: f64,
    /// The calibrated intrinsics and distortion.
    pub camera: CameraModel,
    /// Per view: Rodrigues rotation vector board → camera (rad), with `tvecs`.
    pub rvecs: Vec<Vector3<f64>>,
    /// Per view: translation board → camera (units of the object points).
    pub tvecs: Vec<Vector3<f64>>,
    /// Standard deviations of (fx, fy, cx, cy, k₁, k₂, p₁, p₂, k₃, k₄, k₅, k₆, s₁…s₄, τx, τy).
    pub std_intrinsics: Vec<f64>,
    /// Per view: (rvec, tvec) standard deviations, 6 values each.
    pub std_extrinsics: Vec<f64>,
    /// RMS reprojection error of each view (px).
    pub per_view_rms_px: Vec<f64>,
}

fn mat_col(v: &[f64]) -> Result<Mat, CvError> {
    Mat::from_slice(v)
        .and_then(|m| m.try_clone())
        .map_err(CvError::wrap("Mat::from_slice"))
}

fn mat3(k: &Matrix3<f64>) -> Result<Mat, CvError> {
    let rows: Vec<[f64; 3]> = (0..3).map(|r| [k[(r, 0)], k[(r, 1)], k[(r, 2)]]).collect();
    Mat::from_slice_2d(&rows).map_err(CvError::wrap("Mat::from_slice_2d"))
}

/// The values of a matrix as f64, row-major (channels interleaved).
pub(crate) fn mat_values(m: &Mat, operation: &'static str) -> Result<Vec<f64>, CvError> {
    mat_to_vec(m, operation)
}

fn mat_to_vec(m: &Mat, operation: &'static str) -> Result<Vec<f64>, CvError> {
    if m.empty() {
        return Ok(Vec::new());
    }
    let mut d = Mat::default();
    m.convert_to(&mut d, core::CV_64F, 1.0, 0.0)
        .map_err(CvError::wrap(operation))?;
    let d = if d.is_continuous() {
        d
    } else {
        d.try_clone().map_err(CvError::wrap(operation))?
    };
    Ok(d.data_typed::<f64>()
        .map_err(CvError::wrap(operation))?
        .to_vec())
}

/// The object / image points of every view as OpenCV vectors (views may hold different numbers
/// of points, e.g. partial ChArUco views or corners left out as gross errors).
fn view_vectors(
    object_points: &[Vec<Point3<f64>>],
    image_points: &[Vec<Point2<f64>>],
) -> (Vector<Vector<Point3f>>, Vector<Vector<Point2f>>) {
    let obj = object_points
        .iter()
        .map(|v| {
            v.iter()
                .map(|p| Point3f::new(p.x as f32, p.y as f32, p.z as f32))
                .collect()
        })
        .collect();
    (obj, image_points.iter().map(|v| points_in(v)).collect())
}

/// Coefficient vector handed to OpenCV: 5 (or 8 for the rational model), 4 for fisheye.
fn dist_coeffs(d: &Distortion) -> Vec<f64> {
    let mut c = d.to_opencv();
    if d.is_rational() {
        c.resize(8, 0.0);
    }
    c
}

/// Calibration over all views: `calibrateCameraExtended` for the radial–tangential model,
/// `cv::fisheye::calibrate` (flags `CALIB_RECOMPUTE_EXTRINSIC | CALIB_FIX_SKEW`, and
/// `CALIB_FIX_PRINCIPAL_POINT` when `flags` fixes it; criteria 100 / DBL_EPSILON, OpenCV's
/// default) for [`LensModel::Fisheye`]. Object points are in the board frame (any length unit;
/// tvecs come out in it). With `guess`, `CALIB_USE_INTRINSIC_GUESS` is set and the guess's K and
/// distortion start the optimisation (and fix what the flags fix). The fisheye calibration
/// returns no standard deviations or per-view errors (empty vectors): the caller computes them.
pub fn calibrate_camera(
    object_points: &[Vec<Point3<f64>>],
    image_points: &[Vec<Point2<f64>>],
    image_size_px: (u32, u32),
    flags: CalibFlags,
    lens: LensModel,
    guess: Option<&CameraModel>,
) -> Result<CvCalibration, CvError> {
    let (obj, img) = view_vectors(object_points, image_points);
    let size = Size::new(image_size_px.0 as i32, image_size_px.1 as i32);
    let (mut rv, mut tv) = (Vector::<Mat>::new(), Vector::<Mat>::new());
    let (mut sdi, mut sde, mut pve) = (Mat::default(), Mat::default(), Mat::default());
    let (mut k, mut d) = match guess {
        Some(g) => (mat3(&g.k())?, mat_col(&dist_coeffs(&g.distortion))?),
        None => (Mat::default(), Mat::default()),
    };
    let (rms, op) = if lens == LensModel::Fisheye {
        let mut bits = calib3d::Fisheye_CALIB_RECOMPUTE_EXTRINSIC | calib3d::Fisheye_CALIB_FIX_SKEW;
        if flags.fix_principal_point {
            bits |= calib3d::Fisheye_CALIB_FIX_PRINCIPAL_POINT;
        }
        if guess.is_some() {
            bits |= calib3d::Fisheye_CALIB_USE_INTRINSIC_GUESS;
        }
        let crit = TermCriteria::new(
            core::TermCriteria_COUNT + core::TermCriteria_EPS,
            100,
            f64::EPSILON,
        )
        .map_err(CvError::wrap("TermCriteria"))?;
        let rms = calib3d::calibrate(
            &obj, &img, size, &mut k, &mut d, &mut rv, &mut tv, bits, crit,
        )
        .map_err(CvError::wrap("fisheye::calibrate"))?;
        (rms, "fisheye::calibrate")
    } else {
        let mut bits = flags.bits();
        if let Some(g) = guess {
            bits |= calib3d::CALIB_USE_INTRINSIC_GUESS;
            let mut c = g.distortion.to_opencv();
            if flags.rational {
                c.resize(8, 0.0);
            }
            d = mat_col(&c)?;
        }
        let crit = TermCriteria::new(
            core::TermCriteria_COUNT + core::TermCriteria_EPS,
            30,
            f64::EPSILON,
        )
        .map_err(CvError::wrap("TermCriteria"))?;
        let rms = calib3d::calibrate_camera_extended(
            &obj, &img, size, &mut k, &mut d, &mut rv, &mut tv, &mut sdi, &mut sde, &mut pve, bits,
            crit,
        )
        .map_err(CvError::wrap("calibrateCameraExtended"))?;
        (rms, "calibrateCameraExtended")
    };
    let kv = mat_to_vec(&k, "camera matrix")?;
    if kv.len() != 9 {
        return Err(CvError::Unexpected {
            operation: op,
            detail: format!("camera matrix has {} values", kv.len()),
        });
    }
    let dv = mat_to_vec(&d, "distortion")?;
    let dist = if lens == LensModel::Fisheye {
        (dv.len() == 4).then(|| Distortion::fisheye([dv[0], dv[1], dv[2], dv[3]]))
    } else {
        match dv.len() {
            4 | 5 | 8 => Distortion::from_opencv(&dv),
            n if n > 8 && dv[8..].iter().all(|x| *x == 0.0) => Distortion::from_opencv(&dv[..8]),
            _ => None,
        }
    }
    .ok_or_else(|| CvError::Unexpected {
        operation: op,
        detail: format!("{} distortion coefficients", dv.len()),
    })?;
    let vec3 = |m: &Mat| -> Result<Vector3<f64>, CvError> {
        let v = mat_to_vec(m, "rvec/tvec")?;
        (v.len() == 3)
            .then(|| Vector3::new(v[0], v[1], v[2]))
            .ok_or_else(|| CvError::Unexpected {
                operation: op,
                detail: format!("pose vector of {} values", v.len()),
            })
    };
    Ok(CvCalibration {
        rms_px: rms,
        camera: CameraModel {
            fx_px: kv[0],
            fy_px: kv[4],
            cx_px: kv[2],
            cy_px: kv[5],
            skew_px: kv[1],
            distortion: dist,
            width_px: image_size_px.0,
            height_px: image_size_px.1,
        },
        rvecs: rv.iter().map(|m| vec3(&m)).collect::<Result<_, _>>()?,
        tvecs: tv.iter().map(|m| vec3(&m)).collect::<Result<_, _>>()?,
        std_intrinsics: mat_to_vec(&sdi, "stdDeviationsIntrinsics")?,
        std_extrinsics: mat_to_vec(&sde, "stdDeviationsExtrinsics")?,
        per_view_rms_px: mat_to_vec(&pve, "perViewErrors")?,
    })
}

/// Projected points of one view and their Jacobian.
#[derive(Debug, Clone, PartialEq)]
pub struct Projection {
    /// The projected points (px), in the order of the object points.
    pub points_px: Vec<Point2<f64>>,
    /// 2N × (4 + n_d + 6): rows u₀, v₀, u₁, v₁, …; columns fx, fy, cx, cy, the n_d distortion
    /// coefficients in OpenCV's order ([`Distortion::to_opencv`], 8 for the rational model),
    /// then rvec (3) and tvec (3).
    pub jacobian: DMatrix<f64>,
}

/// `projectPoints` (or `fisheye::projectPoints`) of board points through one pose, with the
/// Jacobian OpenCV computes, reordered to [`Projection::jacobian`]'s columns.
pub fn project_points_jacobian(
    camera: &CameraModel,
    object_points: &[Point3<f64>],
    rvec: &Vector3<f64>,
    tvec: &Vector3<f64>,
) -> Result<Projection, CvError> {
    let obj: Vector<core::Point3d> = object_points
        .iter()
        .map(|p| core::Point3d::new(p.x, p.y, p.z))
        .collect();
    let n = object_points.len();
    let coeffs = dist_coeffs(&camera.distortion);
    let nd = coeffs.len();
    if n == 0 {
        return Ok(Projection {
            points_px: Vec::new(),
            jacobian: DMatrix::zeros(0, 10 + nd),
        });
    }
    let k = mat3(&camera.k())?;
    let d = mat_col(&coeffs)?;
    let r = mat_col(rvec.as_slice())?;
    let t = mat_col(tvec.as_slice())?;
    let mut img = Vector::<core::Point2d>::new();
    let mut jac = Mat::default();
    let fisheye = camera.distortion.is_fisheye();
    if fisheye {
        calib3d::fisheye_project_points_vec(&obj, &mut img, &r, &t, &k, &d, 0.0, &mut jac)
            .map_err(CvError::wrap("fisheye::projectPoints"))?;
    } else {
        calib3d::project_points(&obj, &r, &t, &k, &d, &mut img, &mut jac, 0.0)
            .map_err(CvError::wrap("projectPoints"))?;
    }
    let jv = mat_to_vec(&jac, "projectPoints jacobian")?;
    let cols = jv.len() / (2 * n).max(1);
    // Source column of each output column (fx, fy, cx, cy, d…, rvec, tvec).
    let map: Vec<usize> = if fisheye {
        // fisheye: f(2), c(2), k(4), om(3), T(3), alpha(1)
        (0..8).chain(8..11).chain(11..14).collect()
    } else {
        // projectPoints: rvec(3), tvec(3), f(2), c(2), dist(nd)
        (6..10).chain(10..10 + nd).chain(0..3).chain(3..6).collect()
    };
    if jv.len() != 2 * n * cols || map.iter().any(|&c| c >= cols) || map.len() != 10 + nd {
        return Err(CvError::Unexpected {
            operation: "projectPoints",
            detail: format!("jacobian of {} values for {n} points", jv.len()),
        });
    }
    let jacobian = DMatrix::from_fn(2 * n, map.len(), |i, j| jv[i * cols + map[j]]);
    Ok(Projection {
        points_px: img.iter().map(|p| Point2::new(p.x, p.y)).collect(),
        jacobian,
    })
}

fn undistort_mat(src: &Mat, camera: &CameraModel, new_k: &Matrix3<f64>) -> Result<Mat, CvError> {
    let k = mat3(&camera.k())?;
    let nk = mat3(new_k)?;
    let d = mat_col(&dist_coeffs(&camera.distortion))?;
    let size = Size::new(camera.width_px as i32, camera.height_px as i32);
    let (mut m1, mut m2) = (Mat::default(), Mat::default());
    if camera.distortion.is_fisheye() {
        let eye = mat3(&Matrix3::identity())?;
        calib3d::fisheye_init_undistort_rectify_map(
            &k,
            &d,
            &eye,
            &nk,
            size,
            core::CV_16SC2,
            &mut m1,
            &mut m2,
        )
        .map_err(CvError::wrap("fisheye::initUndistortRectifyMap"))?;
    } else {
        calib3d::init_undistort_rectify_map(
            &k,
            &d,
            &Mat::default(),
            &nk,
            size,
            core::CV_16SC2,
            &mut m1,
            &mut m2,
        )
        .map_err(CvError::wrap("initUndistortRectifyMap"))?;
    }
    let mut dst = Mat::default();
    imgproc::remap(
        src,
        &mut dst,
        &m1,
        &m2,
        imgproc::INTER_LINEAR,
        core::BORDER_CONSTANT,
        Scalar::all(0.0),
    )
    .map_err(CvError::wrap("remap"))?;
    Ok(dst)
}

/// Whole-image undistortion (`initUndistortRectifyMap` + bilinear `remap`) into a camera with
/// matrix `new_k` and no distortion; pixels with no source are black.
pub fn undistort_rgb(
    img: &RgbImage,
    camera: &CameraModel,
    new_k: &Matrix3<f64>,
) -> Result<RgbImage, CvError> {
    rgb_from_mat(&undistort_mat(&mat_from_rgb(img)?, camera, new_k)?)
}

/// Grey version of [`undistort_rgb`].
pub fn undistort_gray(
    img: &GrayImage,
    camera: &CameraModel,
    new_k: &Matrix3<f64>,
) -> Result<GrayImage, CvError> {
    gray_from_mat(&undistort_mat(&mat_from_gray(img)?, camera, new_k)?)
}

/// `getOptimalNewCameraMatrix`: `alpha` 0 keeps only valid pixels, 1 keeps all source pixels.
/// For the fisheye model `fisheye::estimateNewCameraMatrixForUndistortRectify` with
/// balance = `alpha` (0: the focal length that keeps the image's centre scale, 1: every source
/// pixel kept), R = I, fov_scale 1.
pub fn optimal_new_camera_matrix(
    camera: &CameraModel,
    alpha: f64,
) -> Result<Matrix3<f64>, CvError> {
    let k = mat3(&camera.k())?;
    let d = mat_col(&dist_coeffs(&camera.distortion))?;
    let size = Size::new(camera.width_px as i32, camera.height_px as i32);
    let m = if camera.distortion.is_fisheye() {
        let mut p = Mat::default();
        let eye = mat3(&Matrix3::identity())?;
        calib3d::estimate_new_camera_matrix_for_undistort_rectify(
            &k, &d, size, &eye, &mut p, alpha, size, 1.0,
        )
        .map_err(CvError::wrap(
            "fisheye::estimateNewCameraMatrixForUndistortRectify",
        ))?;
        p
    } else {
        calib3d::get_optimal_new_camera_matrix(&k, &d, size, alpha, size, None, false)
            .map_err(CvError::wrap("getOptimalNewCameraMatrix"))?
    };
    let v = mat_to_vec(&m, "getOptimalNewCameraMatrix")?;
    if v.len() != 9 {
        return Err(CvError::Unexpected {
            operation: "getOptimalNewCameraMatrix",
            detail: format!("{} values", v.len()),
        });
    }
    Ok(Matrix3::from_row_slice(&v))
}

/// `undistortPointsIter(…, R = I, P = K)` (for fisheye `fisheye::undistortPoints`) with
/// criteria COUNT + EPS (100, 1e-12): the undistorted pixels of an ideal camera with the same K.
pub fn undistort_points(
    camera: &CameraModel,
    points: &[Point2<f64>],
) -> Result<Vec<Point2<f64>>, CvError> {
    let k = mat3(&camera.k())?;
    let d = mat_col(&dist_coeffs(&camera.distortion))?;
    let src: Vector<core::Point2d> = points
        .iter()
        .map(|p| core::Point2d::new(p.x, p.y))
        .collect();
    let mut dst = Vector::<core::Point2d>::new();
    let crit = TermCriteria::new(
        core::TermCriteria_COUNT + core::TermCriteria_EPS,
        100,
        1e-12,
    )
    .map_err(CvError::wrap("TermCriteria"))?;
    if camera.distortion.is_fisheye() {
        calib3d::fisheye_undistort_points(&src, &mut dst, &k, &d, &Mat::default(), &k, crit)
            .map_err(CvError::wrap("fisheye::undistortPoints"))?;
    } else {
        calib3d::undistort_points_iter(&src, &mut dst, &k, &d, &Mat::default(), &k, crit)
            .map_err(CvError::wrap("undistortPointsIter"))?;
    }
    Ok(dst.iter().map(|p| Point2::new(p.x, p.y)).collect())
}

/// A view with OpenCV's coloured chessboard drawing of the detected corners and a red tilted
/// cross at every reprojected point.
pub fn draw_calibration_overlay(
    img: &GrayImage,
    pattern: (u32, u32),
    detected: &[Point2<f64>],
    reprojected: &[Point2<f64>],
) -> Result<RgbImage, CvError> {
    let g = mat_from_gray(img)?;
    let mut bgr = Mat::default();
    imgproc::cvt_color(&g, &mut bgr, imgproc::COLOR_GRAY2BGR, 0)
        .map_err(CvError::wrap("cvtColor"))?;
    let complete = detected.len() == (pattern.0 * pattern.1) as usize;
    calib3d::draw_chessboard_corners(&mut bgr, size(pattern), &points_in(detected), complete)
        .map_err(CvError::wrap("drawChessboardCorners"))?;
    for p in reprojected {
        let q = core::Point::new(p.x.round() as i32, p.y.round() as i32);
        imgproc::draw_marker(
            &mut bgr,
            q,
            Scalar::new(0.0, 0.0, 255.0, 0.0),
            imgproc::MARKER_TILTED_CROSS,
            7,
            1,
            imgproc::LINE_AA,
        )
        .map_err(CvError::wrap("drawMarker"))?;
    }
    rgb_from_mat(&bgr)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_round_trip() {
        let f = CalibFlags {
            rational: true,
            zero_tangent: true,
            ..Default::default()
        };
        assert_eq!(
            f.bits(),
            calib3d::CALIB_RATIONAL_MODEL | calib3d::CALIB_ZERO_TANGENT_DIST
        );
        assert_eq!(
            CalibFlags::from_bits(f.bits() | calib3d::CALIB_USE_INTRINSIC_GUESS),
            (f, 0)
        );
        assert_eq!(
            CalibFlags::from_bits(2 | 16).1,
            16,
            "unknown CALIB_FIX_FOCAL_LENGTH is returned"
        );
    }
}
