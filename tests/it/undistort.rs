//! `tendon-bench undistort`: a folder of views rendered through a distorting camera comes out
//! as the same scenes rendered through the ideal (distortion-free) camera with the same K.

use crate::calib_fixtures;
use crate::util;

use calib_fixtures::{small_board, small_camera};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use tendon_bench::camera::calibfile::{to_opencv_yaml, CalibrationFile};
use tendon_bench::camera::Distortion;
use tendon_bench::synth::{
    render, Checkerboard, Colour, PatternPlane, Photometric, RenderOptions, Scene,
};
use util::run;

#[test]
fn undistorted_images_match_the_ideal_camera() {
    let cam = small_camera();
    let ideal = tendon_bench::camera::CameraModel {
        distortion: Distortion::default(),
        ..cam
    };
    let scene = Scene::new(Colour::grey(0.5)).with(PatternPlane::new(
        Isometry3::identity(),
        Checkerboard::new(small_board()),
    ));
    let pose = Isometry3::from_parts(
        Translation3::new(-60.0, -40.0, 260.0),
        UnitQuaternion::from_euler_angles(0.2, -0.25, 0.1),
    );
    let ro = RenderOptions { supersampling: 3 };
    let develop = |c| {
        Photometric::default()
            .develop_gray(&render(&scene, c, &pose, &ro).unwrap())
            .unwrap()
    };
    let (distorted, truth) = (develop(&cam), develop(&ideal));
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("in");
    std::fs::create_dir(&input).unwrap();
    distorted.save(input.join("a.png")).unwrap();
    image::GrayImage::from_pixel(100, 80, image::Luma([0]))
        .save(input.join("odd_size.png"))
        .unwrap();
    let cal = d.path().join("cam.yml");
    std::fs::write(&cal, to_opencv_yaml(&CalibrationFile::from_camera(cam))).unwrap();
    let out = d.path().join("out");
    let (code, stdout, err) = run(&[
        "undistort",
        "--calib",
        cal.to_str().unwrap(),
        input.to_str().unwrap(),
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        code, 3,
        "one of two images has the wrong size: {stdout}\n{err}"
    );
    assert!(
        err.contains("odd_size.png: image is 100×80 px, the calibration")
            && err.contains("is for 320×240 px"),
        "{err}"
    );
    // The undistorted images' calibration: the calibrated K (no --alpha), no distortion.
    let written = tendon_bench::camera::read_calibration(&out.join("camera.yml")).unwrap();
    assert_eq!(written.camera, ideal);
    assert!(err.contains("output images' camera: fx"), "{err}");
    let got = image::open(out.join("a.png")).unwrap().into_luma8();
    // Mean absolute difference over the interior (bilinear resampling blurs edges a little).
    let mad = |a: &image::GrayImage, b: &image::GrayImage| {
        let mut s = 0.0;
        let mut n = 0.0;
        for y in 20..220 {
            for x in 20..300 {
                s += (a.get_pixel(x, y).0[0] as f64 - b.get_pixel(x, y).0[0] as f64).abs();
                n += 1.0;
            }
        }
        s / n
    };
    let (after, before) = (mad(&got, &truth), mad(&distorted, &truth));
    assert!(
        after < 2.5 && after < before / 4.0,
        "mean |Δ| to the ideal render: {after:.2} levels after, {before:.2} before"
    );
    // Refusals: into the input folder, over an existing output without --force.
    let (code, _, err) = run(&[
        "undistort",
        "--calib",
        cal.to_str().unwrap(),
        input.to_str().unwrap(),
        input.join("sub").to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("inside the input folder"), "{err}");
    let single = out.join("a.png");
    let (code, _, err) = run(&[
        "undistort",
        "--calib",
        cal.to_str().unwrap(),
        input.join("a.png").to_str().unwrap(),
        single.to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(
        err.contains("a.png already exists (pass --force to overwrite)"),
        "{err}"
    );
    let (code, _, err) = run(&[
        "undistort",
        "--calib",
        cal.to_str().unwrap(),
        "--alpha",
        "0.5",
        "--force",
        input.join("a.png").to_str().unwrap(),
        single.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    // With --alpha the output camera matrix is getOptimalNewCameraMatrix's, printed (a single
    // image gets no file) and written for a folder.
    let k = tendon_bench::cv::optimal_new_camera_matrix(&cam, 0.5).unwrap();
    let printed = format!(
        "fx {:.3} fy {:.3} cx {:.3} cy {:.3} px",
        k[(0, 0)],
        k[(1, 1)],
        k[(0, 2)],
        k[(1, 2)]
    );
    assert!(err.contains(&printed), "{printed} not in {err}");
    assert!(
        (k[(0, 0)] - cam.fx_px).abs() > 1.0,
        "alpha 0.5 keeps fx: {k}"
    );
    let out2 = d.path().join("out-alpha");
    let (code, _, err) = run(&[
        "undistort",
        "--calib",
        cal.to_str().unwrap(),
        "--alpha",
        "0.5",
        input.to_str().unwrap(),
        out2.to_str().unwrap(),
    ]);
    assert_eq!(code, 3, "{err}");
    let written = tendon_bench::camera::read_calibration(&out2.join("camera.yml")).unwrap();
    assert_eq!(written.camera.k(), k);
    assert_eq!(written.camera.distortion, Distortion::default());
    // A single image is never written into its own folder (a folder of frames).
    let (code, _, err) = run(&[
        "undistort",
        "--calib",
        cal.to_str().unwrap(),
        input.join("a.png").to_str().unwrap(),
        input.join("a_undistorted.png").to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("the input folder"), "{err}");
    assert!(!input.join("a_undistorted.png").exists());
}

fn reference() -> serde_json::Value {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("calib/reference/opencv-reference.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn pts(v: &serde_json::Value) -> Vec<nalgebra::Point2<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| nalgebra::Point2::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect()
}

/// A ROS `equidistant` camera_info and an OpenCV fisheye file (`fisheye_model: 1`, written by
/// cv2.FileStorage) are read as the fisheye model, and their points undistort to within
/// 0.01 px of cv2.fisheye.undistortPoints (golden values from scripts/opencv_reference_sets.py),
/// both through tendon-bench's own inversion (what `measure` uses) and through the OpenCV
/// adapter. Pixels whose distorted angle θ_d exceeds π/2 have no ray under the model: OpenCV
/// clamps θ_d there and returns a point on another ray; tendon-bench reports an error instead.
#[test]
fn fisheye_files_undistort_like_cv2_fisheye() {
    use tendon_bench::camera::read_calibration;
    use tendon_bench::camera::undistort::PointUndistorter;
    let r = reference();
    let f = &r["fisheye"];
    let pixels = pts(&f["pixels_px"]);
    let want = pts(&f["undistorted_px"]);
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/calib_fixtures/opencv-files");
    for name in ["fisheye.yml", "fisheye-ros.yaml"] {
        let file = read_calibration(&dir.join(name)).unwrap();
        let cam = file.camera;
        assert!(cam.distortion.is_fisheye(), "{name}");
        assert_eq!(
            cam.distortion.to_opencv(),
            vec![0.061, -0.014, 0.0052, -0.0011]
        );
        let u = PointUndistorter::new(cam);
        let theirs = tendon_bench::cv::undistort_points(&cam, &pixels).unwrap();
        let (mut compared, mut refused) = (0, 0);
        for ((p, w), t) in pixels.iter().zip(&want).zip(&theirs) {
            let theta_d = cam.pixel_to_distorted_normalized(*p).norm();
            if theta_d >= std::f64::consts::FRAC_PI_2 {
                assert!(u.undistorted_px(*p).is_err(), "{name}: {p:?} has no ray");
                refused += 1;
                continue;
            }
            let ours = u.undistorted_px(*p).unwrap();
            assert!(
                (ours - w).norm() < 0.01,
                "{name}: {p:?}: ours {ours:?}, cv2 {w:?}"
            );
            assert!((t - w).norm() < 0.01, "{name}: adapter {t:?}, cv2 {w:?}");
            compared += 1;
        }
        assert!(
            compared >= 45 && refused <= 18,
            "{compared} compared, {refused} refused"
        );
    }
}

/// A distortion model the tool does not implement is an error naming file, key and value.
#[test]
fn unknown_distortion_model_is_an_error() {
    let d = tempfile::tempdir().unwrap();
    let ros = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/calib_fixtures/opencv-files/fisheye-ros.yaml"),
    )
    .unwrap();
    let p = d.path().join("omni.yaml");
    std::fs::write(&p, ros.replace("equidistant", "kannala_brandt8")).unwrap();
    let e = tendon_bench::camera::read_calibration(&p)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("omni.yaml: line 8: key 'distortion_model': unknown or unsupported distortion model 'kannala_brandt8'"),
        "{e}"
    );
    let img = d.path().join("a.png");
    image::GrayImage::from_pixel(64, 48, image::Luma([9]))
        .save(&img)
        .unwrap();
    let (code, _, err) = run(&[
        "undistort",
        "--calib",
        p.to_str().unwrap(),
        img.to_str().unwrap(),
        d.path().join("o.png").to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("kannala_brandt8"), "{err}");
}
