//! `tendon-bench undistort`: a folder of views rendered through a distorting camera comes out
//! as the same scenes rendered through the ideal (distortion-free) camera with the same K.

mod calib_fixtures;
mod util;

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
}
