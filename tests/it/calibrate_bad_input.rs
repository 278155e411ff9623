//! Bad input to `tendon-bench calibrate` and `tendon-bench undistort`: each case gets a clear
//! error naming the file / parameter / value, the right exit code (1 error, 3 partial), and no
//! panic. Fixtures are small synthetic views (320 × 240, 7 × 5 board).

use crate::calib_fixtures;
use crate::util;

use calib_fixtures::{small_views, write_views};
use std::path::Path;
use util::run;

fn calibrate(dir: &Path, out: &Path, extra: &[&str]) -> (i32, String, String) {
    let mut args = vec![
        "calibrate",
        dir.to_str().unwrap(),
        "--board",
        "7x5",
        "--square-mm",
        "20",
        "--out",
        out.to_str().unwrap(),
        "--no-holdout",
    ];
    args.extend_from_slice(extra);
    let r = run(&args);
    assert!(!r.2.contains("panicked"), "{}", r.2);
    r
}

#[test]
fn empty_folder_is_an_error() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("empty");
    std::fs::create_dir(&input).unwrap();
    std::fs::write(input.join("notes.txt"), "not an image extension").unwrap();
    let (code, _, err) = calibrate(&input, &d.path().join("o.yml"), &[]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("empty: no image files") && err.contains("1 other files ignored"),
        "{err}"
    );
    let (code, _, err) = calibrate(&d.path().join("missing"), &d.path().join("o.yml"), &[]);
    assert_eq!(code, 1);
    assert!(err.contains("missing: not a folder"), "{err}");
}

/// One run covers: a non-image file with an image extension, a truncated JPEG, an image of a
/// different size, and a view without the board. Each is reported by name and the run
/// finishes with the good views (exit 3 = partial); nothing is written into the input folder.
#[test]
fn bad_files_are_reported_and_the_run_goes_on() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("views");
    let views = small_views(4, 21);
    write_views(&input, &views);
    std::fs::write(input.join("notes.jpg"), "this is text, not a JPEG").unwrap();
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90)
        .encode_image(&views[0].image)
        .unwrap();
    std::fs::write(input.join("cut.jpg"), &jpeg[..jpeg.len() / 2]).unwrap();
    image::imageops::resize(
        &views[1].image,
        160,
        120,
        image::imageops::FilterType::Triangle,
    )
    .save(input.join("small.png"))
    .unwrap();
    image::GrayImage::from_pixel(320, 240, image::Luma([128]))
        .save(input.join("blank.png"))
        .unwrap();
    let before: Vec<_> = std::fs::read_dir(&input)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    let out = d.path().join("out/cam.yml");
    let (code, stdout, err) = calibrate(&input, &out, &[]);
    assert_eq!(code, 3, "{stdout}\n{err}");
    assert!(
        err.contains("notes.jpg: unreadable") && err.contains("not an image"),
        "{err}"
    );
    assert!(
        err.contains("cut.jpg: unreadable") && err.contains("truncated JPEG"),
        "{err}"
    );
    assert!(
        err.contains("small.png: wrong size")
            && err.contains("160×120 px, the other views are 320×240 px"),
        "{err}"
    );
    assert!(
        err.contains("blank.png: no board") && err.contains("no 7x5 board found"),
        "{err}"
    );
    assert!(stdout.contains("4 usable, 4 kept"), "{stdout}");
    assert!(out.is_file());
    let after: Vec<_> = std::fs::read_dir(&input)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(before, after, "nothing written into the input folder");
    // An output inside the input folder is refused before any work.
    let (code, _, err) = calibrate(&input, &input.join("cam.yml"), &[]);
    assert_eq!(code, 1);
    assert!(err.contains("is inside the input folder"), "{err}");
}

#[test]
fn board_missing_everywhere_or_wrong_size_or_too_few_views() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("views");
    write_views(&input, &small_views(3, 5));
    // The photos show a 7x5 board; 8x5 / 8x6 (the squares counted instead of the inner
    // corners) are not found anywhere. (A smaller size such as 6x5 is a real sub-grid of the
    // board, which findChessboardCornersSB may legitimately find.)
    for wrong in ["8x5", "8x6"] {
        let (code, _, err) = run(&[
            "calibrate",
            input.to_str().unwrap(),
            "--board",
            wrong,
            "--square-mm",
            "20",
            "--out",
            d.path().join("o.yml").to_str().unwrap(),
        ]);
        assert_eq!(code, 1, "{err}");
        assert!(
            err.contains(&format!(
                "board {wrong} (inner corners) was not found in any of the 3 readable views"
            )),
            "{err}"
        );
    }
    // Two usable views of three: too few.
    image::GrayImage::from_pixel(320, 240, image::Luma([200]))
        .save(input.join("view02.png"))
        .unwrap();
    let (code, _, err) = calibrate(&input, &d.path().join("o.yml"), &[]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("only 2 usable views, at least 3 are needed")
            && err.contains("view02.png: no board"),
        "{err}"
    );
    // Bad parameters are named.
    for (board, square, extra, needle) in [
        ("7by5", "20", None, "invalid board '7by5'"),
        ("7x5", "-3", None, "square_mm = -3"),
        (
            "7x5",
            "20",
            Some(["--subpix-window", "big"]),
            "subpix_window = big",
        ),
        ("7x5", "20", Some(["--gross-k", "0"]), "gross_k = 0"),
    ] {
        let mut a = vec![
            "calibrate",
            input.to_str().unwrap(),
            "--board",
            board,
            "--square-mm",
            square,
        ];
        a.extend(extra.iter().flatten());
        let (code, _, err) = run(&a);
        assert_eq!(code, 1, "{a:?}: {err}");
        assert!(err.contains(needle), "{a:?}: {err}");
    }
}

#[test]
fn existing_output_is_kept_unless_forced() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("views");
    write_views(&input, &small_views(3, 9));
    let out = d.path().join("cam.yml");
    std::fs::write(&out, "precious").unwrap();
    let (code, _, err) = calibrate(&input, &out, &[]);
    assert_eq!(code, 1);
    assert!(
        err.contains("cam.yml already exists (pass --force to overwrite)"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "precious");
    let (code, _, err) = calibrate(&input, &out, &["--force", "--overlays"]);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::read_to_string(&out)
        .unwrap()
        .starts_with("%YAML:1.0\n---\n"));
    // Three overlays (beside them the output guard's journal, `.tendon-bench-files`).
    assert_eq!(
        std::fs::read_dir(d.path().join("cam.overlays"))
            .unwrap()
            .flatten()
            .filter(|e| e.path().extension().is_some_and(|x| x == "png"))
            .count(),
        3
    );
}

/// A malformed calibration file stops `undistort` with the line and key at fault.
#[test]
fn malformed_calibration_yaml_names_key_and_line() {
    let d = tempfile::tempdir().unwrap();
    let img = d.path().join("a.png");
    image::GrayImage::from_pixel(32, 24, image::Luma([9]))
        .save(&img)
        .unwrap();
    let cases = [
        ("%YAML:1.0\n---\nimage_width: 32\nimage_height: 24\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0., 2. ]\n", "line 5: key 'camera_matrix': 3 × 3 matrix needs 9 values, 'data' has 3"),
        ("%YAML:1.0\n---\nimage_width: 32\n  image_height: 24\n", "line 4: OpenCV FileStorage cannot read it: Incorrect indentation"),
        ("%YAML:1.0\n---\nimage_height: 24\n", "key 'camera_matrix': missing"),
    ];
    for (i, (text, needle)) in cases.iter().enumerate() {
        let cal = d.path().join(format!("bad{i}.yml"));
        std::fs::write(&cal, text).unwrap();
        let (code, _, err) = run(&[
            "undistort",
            "--calib",
            cal.to_str().unwrap(),
            img.to_str().unwrap(),
            d.path().join("o.png").to_str().unwrap(),
        ]);
        assert_eq!(code, 1, "{err}");
        assert!(
            err.contains(&format!("bad{i}.yml: {needle}")),
            "'{err}' lacks '{needle}'"
        );
    }
}

/// Thirteen copies of one photo leave the focal length undetermined: an error naming the
/// duplicates, no calibration written.
#[test]
fn copies_of_one_photo_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("copies");
    std::fs::create_dir(&input).unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/opencv-left/left01.jpg");
    for i in 0..13 {
        std::fs::copy(&src, input.join(format!("c{i:02}.jpg"))).unwrap();
    }
    let out = d.path().join("o.yml");
    let (code, _, err) = run(&[
        "calibrate",
        input.to_str().unwrap(),
        "--board",
        "9x6",
        "--square-mm",
        "25",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("only 1 distinct view,") && err.contains("12 near-duplicate(s) of c00.jpg"),
        "{err}"
    );
    assert!(!out.exists());
}

/// Boards moved but never tilted relative to each other cannot determine the focal length.
#[test]
fn boards_without_tilt_variety_are_refused() {
    use calib_fixtures::{small_board, small_camera};
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};
    use tendon_bench::synth::{
        render, Checkerboard, Colour, PatternPlane, Photometric, RenderOptions, Scene,
    };
    let scene = Scene::new(Colour::grey(0.5)).with(PatternPlane::new(
        Isometry3::identity(),
        Checkerboard::new(small_board()),
    ));
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("flat");
    std::fs::create_dir(&input).unwrap();
    let rot = UnitQuaternion::from_euler_angles(0.25, -0.2, 0.05);
    for (i, (x, y, z)) in [
        (-70.0, -45.0, 300.0),
        (-40.0, -60.0, 330.0),
        (-90.0, -30.0, 280.0),
        (-60.0, -40.0, 360.0),
    ]
    .iter()
    .enumerate()
    {
        let pose = Isometry3::from_parts(Translation3::new(*x, *y, *z), rot);
        let img = Photometric {
            seed: i as u64,
            noise_sigma_levels: 1.0,
            blur_sigma_px: 0.6,
            ..Default::default()
        }
        .develop_gray(
            &render(
                &scene,
                &small_camera(),
                &pose,
                &RenderOptions { supersampling: 2 },
            )
            .unwrap(),
        )
        .unwrap();
        img.save(input.join(format!("f{i}.png"))).unwrap();
    }
    let (code, _, err) = calibrate(&input, &d.path().join("o.yml"), &[]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("cannot determine the focal length")
            && err.contains("board orientations differ by at most"),
        "{err}"
    );
}

/// A folder without the board stops after the first photos with an error naming the board.
#[test]
fn boardless_folder_stops_early() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("none");
    std::fs::create_dir(&input).unwrap();
    for i in 0..11 {
        image::GrayImage::from_fn(320, 240, |x, y| {
            image::Luma([((x * 7 + y * 13 + i * 31) % 251) as u8])
        })
        .save(input.join(format!("n{i:02}.png")))
        .unwrap();
    }
    let (code, _, err) = calibrate(&input, &d.path().join("o.yml"), &[]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("board 7x5 (inner corners) was not found in any of the 8 readable views")
            && err.contains("3 more photos not examined"),
        "{err}"
    );
}

/// Hostile calibration files: each is an error naming the file (and line, key, value where
/// there is one), quickly, without a crash.
#[test]
fn hostile_calibration_files_are_refused_with_a_reason() {
    let d = tempfile::tempdir().unwrap();
    let img = d.path().join("a.png");
    image::GrayImage::from_pixel(640, 480, image::Luma([9]))
        .save(&img)
        .unwrap();
    let good = "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 532.8, 0., 342.5, 0., 532.9, 233.9, 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n   data: [ -0.28, 0.029, 0.0012, -0.00014, 0.155 ]\n";
    let big = format!("{good}{}", "# padding\n".repeat(120_000));
    let deep_flow = format!("{good}extra: {}1{}\n", "[".repeat(5000), "]".repeat(5000));
    let deep_ros: String = "image_width: 640\n".to_string()
        + &(0..300)
            .map(|i| format!("{}k{i}:\n", " ".repeat(i)))
            .collect::<String>();
    let cases: Vec<(&str, String, &str)> = vec![
        ("big.yml", big, "more than the 1048576 bytes accepted"),
        ("deep.yml", deep_flow, "levels deep"),
        ("deep_ros.yaml", deep_ros, "nested more than 64 levels deep"),
        (
            "nan.yml",
            good.replace("342.5", ".Nan"),
            "key 'camera_matrix': element (1, 3) (cx) is NaN",
        ),
        (
            "k1.yml",
            good.replace("-0.28,", "1e6,"),
            "key 'distortion_coefficients': implausible distortion",
        ),
        (
            "model.yml",
            good.replace("image_width", "fisheye_model: 2\nimage_width"),
            "key 'fisheye_model': expected 0 or 1, found '2'",
        ),
    ];
    for (name, text, needle) in cases {
        let cal = d.path().join(name);
        std::fs::write(&cal, text).unwrap();
        let t0 = std::time::Instant::now();
        let (code, _, err) = run(&[
            "undistort",
            "--calib",
            cal.to_str().unwrap(),
            img.to_str().unwrap(),
            d.path().join("o.png").to_str().unwrap(),
        ]);
        assert_eq!(code, 1, "{name}: {err}");
        assert!(
            err.contains(name) && err.contains(needle),
            "{name}: '{err}' lacks '{needle}'"
        );
        assert!(
            t0.elapsed().as_secs_f64() < 10.0,
            "{name}: {:?}",
            t0.elapsed()
        );
    }
}

/// Corners that fit the board only to ~2.8 px RMS (σ 2 px noise per coordinate on exact
/// projections) are refused as a calibration, naming the RMS and the limit; the same set with
/// σ 0.15 px calibrates, and `max_rms_px` raised accepts the noisy one.
#[test]
fn implausible_rms_is_refused_not_written_as_a_calibration() {
    use calib_fixtures::{corner_set, synthetic_camera, synthetic_poses};
    use tendon_bench::camera::calibrate::{calibrate, CalibrationError, MAX_PLAUSIBLE_RMS_PX};
    use tendon_bench::camera::{BoardGeometry, CalibrationOptions};
    let board = BoardGeometry::new(9, 6, 25.0).unwrap();
    let opts = CalibrationOptions {
        holdout: false,
        gross: None,
        ..CalibrationOptions::new(board)
    };
    let (cam, poses) = (synthetic_camera(), synthetic_poses(12));
    let good = calibrate(&corner_set(&cam, &board, &poses, 0.15, 3), &opts).unwrap();
    assert!(good.rms_px < 0.25, "RMS {}", good.rms_px);
    let noisy = corner_set(&cam, &board, &poses, 2.0, 3);
    match calibrate(&noisy, &opts) {
        Err(
            e @ CalibrationError::ImplausibleRms {
                rms_px, limit_px, ..
            },
        ) => {
            // RMS of the point residuals ≈ σ·√2·√(1 − P/2N), P = 9 + 6·12 of 2N = 1296.
            assert!((rms_px / (2.0 * 2f64.sqrt()) - 1.0).abs() < 0.1, "{rms_px}");
            assert_eq!(limit_px, MAX_PLAUSIBLE_RMS_PX);
            let m = e.to_string();
            assert!(
                m.contains("is above 2 px (--max-rms-px)") && m.contains("--board 9x6"),
                "{m}"
            );
        }
        other => panic!("expected a refusal, got {:?}", other.map(|c| c.rms_px)),
    }
    let lenient = CalibrationOptions {
        max_rms_px: 5.0,
        ..opts
    };
    assert!(calibrate(&noisy, &lenient).unwrap().rms_px > MAX_PLAUSIBLE_RMS_PX);
}

/// A chessboard or circle grid under 3 in a direction is refused before any detection, naming
/// --board, the value and the minimum (2x2 used to reach OpenCV, which failed every view with
/// its raw message).
#[test]
fn boards_under_three_points_a_side_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("views");
    write_views(&input, &small_views(3, 5));
    let out = d.path().join("o.yml");
    for (pattern, board) in [
        ("chessboard", "2x2"),
        ("chessboard", "9x2"),
        ("circles", "2x5"),
        ("acircles", "4x2"),
    ] {
        util::assert_refused(
            &[
                "calibrate",
                input.to_str().unwrap(),
                "--pattern",
                pattern,
                "--board",
                board,
                "--square-mm",
                "20",
                "--out",
                out.to_str().unwrap(),
            ],
            "--board counts",
            &format!("invalid board {board} for --pattern {pattern}"),
            "at least 3x3",
        );
        assert!(!out.exists());
    }
    // 3x3, the minimum, reaches the detectors without OpenCV's pattern-size error.
    let (code, _, err) = run(&[
        "calibrate",
        input.to_str().unwrap(),
        "--board",
        "3x3",
        "--square-mm",
        "20",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(code != 2 && !err.contains("invalid board"), "{err}");
    assert!(!err.contains("should have bigger than 2"), "{err}");
}

/// A PNG whose IDAT runs past the end (its middle cut out, IEND kept) is named as truncated
/// without libpng's own line on stderr; a 16-bit PNG of 10-bit data is named and not used;
/// with one usable view left the error says "1 usable view"; circle-grid photos not found are
/// explained with circles, not chessboard corners.
#[test]
fn damaged_and_low_range_pngs_are_named_and_messages_fit_the_target() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("views");
    write_views(&input, &small_views(1, 9));
    let b = std::fs::read(input.join("view00.png")).unwrap();
    let mut cut = b[..b.len() / 2].to_vec();
    cut.extend_from_slice(&b[b.len() - 12..]);
    std::fs::write(input.join("cut.png"), &cut).unwrap();
    image::ImageBuffer::<image::Luma<u16>, _>::from_fn(320, 240, |x, y| {
        image::Luma([((x + y) as u16 * 2).min(1020)])
    })
    .save(input.join("ten.png"))
    .unwrap();
    let (code, _, err) = calibrate(&input, &d.path().join("o.yml"), &[]);
    assert_eq!(code, 1, "{err}");
    assert!(!err.contains("libpng"), "{err}");
    assert!(
        err.contains("cut.png: truncated PNG file") && err.contains("chunk IDAT at byte"),
        "{err}"
    );
    assert!(
        err.contains("ten.png: 16-bit PNG whose values stay below 4096")
            && err.contains("leaves 4 grey levels"),
        "{err}"
    );
    assert!(
        err.contains("only 1 usable view, at least 3 are needed"),
        "{err}"
    );
    let (code, _, err) = calibrate(&input, &d.path().join("o.yml"), &["--pattern", "circles"]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("board 7x5 (circles) was not found in the 1 readable view")
            && err.contains("circles per row x rows")
            && !err.contains("inner corners"),
        "{err}"
    );
}
