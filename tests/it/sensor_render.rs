//! The sensor model's pictures against their truth, through `measure`, and the pattern
//! mapping's determinism. A lens blur acting on
//! radiance must not move a marker's centre line. Pixels of the realism presets integrate
//! linear light; when they averaged display colours instead, a 1 px defocus bent a straight
//! 3 mm marker's image, and `measure` read 0.87° too much bend at 2.86° with status ok.

use tendon_bench::cv::imgproc::Frame;
use tendon_bench::dataset::Dataset;
use tendon_bench::measure::{decode_frame, measure_frame, BoardMap, MeasureSettings, Setup};
use tendon_bench::output::{OutDir, Policy};
use tendon_bench::synth::bench::{
    moderate_photometric, write_bench_dataset, BenchFrame, BenchJoint, BenchSpec, Realism,
};
use tendon_bench::synth::sensor::SensorPipeline;

/// The phone sensor with every effect off but a uniform 1 px defocus: no noise (a huge
/// exposure, 16-bit ADC), no mosaic, vignetting, lateral colour, chroma denoise, tone curve
/// or sharpening. What is left is radiance blurred by the lens and encoded to sRGB.
fn defocus_only() -> SensorPipeline {
    SensorPipeline {
        natural_vignetting: false,
        focus_sigma_px: 1.0,
        focus_tilt_sigma_px: 0.0,
        lateral_ca_px: 0.0,
        bayer: None,
        white_level_e: 1e9,
        full_well_e: 1.2e9,
        read_noise_e: 0.0,
        adc_bits: 16,
        chroma_denoise_sigma_px: 0.0,
        tone_contrast: 0.0,
        sharpen_amount: 0.0,
        ..SensorPipeline::phone()
    }
}

/// One red joint of `length_mm` (marker as long) in a spec of `seed`, no frames yet.
fn one_joint(length_mm: f64, seed: u64) -> BenchSpec {
    let joints = vec![BenchJoint {
        length_mm,
        marker_length_mm: length_mm,
        colour: "red".into(),
    }];
    BenchSpec::new(joints, seed)
}

/// A frame of the one joint bent by `angle_deg`, moderate illumination of `seed`.
fn frame(angle_deg: f64, seed: u64, jpeg_quality: Option<u8>) -> BenchFrame {
    BenchFrame {
        tension_n: 3.0,
        case: 1,
        angles_deg: vec![angle_deg],
        rotation_deg: 0.0,
        occlude: None,
        photometric: moderate_photometric(seed),
        jpeg_quality,
    }
}

/// `spec` rendered into `dir`, checked as `measure` checks it, and its frames decoded.
fn render(spec: &BenchSpec, dir: &std::path::Path) -> (Dataset, Vec<Frame>) {
    let out = OutDir::open(dir, &[], "synth", Policy::Fresh, true).unwrap();
    write_bench_dataset(spec, &out).unwrap();
    let (ds, problems) = tendon_bench::dataset::check(dir, tendon_bench::camera::read_camera);
    let ds = ds.unwrap_or_else(|| panic!("{problems:?}"));
    let frames = ds
        .frames
        .iter()
        .map(|f| decode_frame(&std::fs::read(ds.root.join(&f.frame)).unwrap()).unwrap())
        .collect();
    (ds, frames)
}

/// A nearly straight 3 mm marker (2.86° and 8°) at 18 px/mm, frontal camera without
/// distortion, camera seed 201, seen through [`defocus_only`], as PNG: the angles are within
/// 0.2° of the truth. Deterministic (no noise); measured +0.11° and −0.02°, where the
/// display-colour average read −0.34° and +0.18°.
#[test]
fn a_defocus_in_radiance_does_not_bend_a_marker() {
    let tmp = tempfile::tempdir().unwrap();
    let mut spec = one_joint(3.0, 201);
    spec.px_per_mm = 18.0;
    spec.tilt_deg = 0.0;
    spec.distortion = tendon_bench::camera::Distortion::default();
    spec.realism = Some(Realism {
        sensor: Some(defocus_only()),
        gloss: None,
        paint: None,
        gaps: Vec::new(),
    });
    let angles_deg = [2.86, 8.0];
    spec.frames = angles_deg.iter().map(|&a| frame(a, 201, None)).collect();
    let (ds, frames) = render(&spec, &tmp.path().join("defocus"));
    // The pattern from the first frame it is found in (as `measure` tries several).
    let board = frames
        .iter()
        .find_map(|f| BoardMap::find(&f.gray().unwrap(), &ds.camera, &ds.rig.pattern).ok())
        .expect("pattern found in a frame");
    let setup = Setup {
        rig: ds.rig.clone(),
        board,
        settings: MeasureSettings::default(),
    };
    let read: Vec<(f64, f64)> = frames
        .iter()
        .zip(angles_deg)
        .map(|(f, truth_deg)| (truth_deg, measure_frame(&setup, f).unwrap()[0].arc.bend_deg))
        .collect();
    for &(truth_deg, bend_deg) in &read {
        eprintln!("defocus only: {truth_deg}° read {bend_deg:.3}°");
    }
    for &(truth_deg, bend_deg) in &read {
        assert!((bend_deg - truth_deg).abs() < 0.2, "{read:?}");
    }
}

/// The pattern mapping is a pure function of the frame: found three times in one process (each
/// search with its own containers), the pose and the residual are the same to the bit. With the
/// corners in a hash map, whose order changes from map to map, the fits summed in a different
/// order each time and a radius in angles.csv changed its last digit between runs.
#[test]
fn the_pattern_mapping_is_the_same_every_time() {
    let tmp = tempfile::tempdir().unwrap();
    let mut spec = one_joint(6.0, 7);
    spec.width_px = 1280;
    spec.height_px = 720;
    spec.supersampling = 4;
    spec.frames.push(frame(12.0, 7, Some(90)));
    let (ds, frames) = render(&spec, &tmp.path().join("pattern"));
    let gray = frames[0].gray().unwrap();
    let maps: Vec<BoardMap> = (0..3)
        .map(|_| BoardMap::find(&gray, &ds.camera, &ds.rig.pattern).unwrap())
        .collect();
    for m in &maps[1..] {
        assert_eq!(m.pose, maps[0].pose);
        assert_eq!(
            m.residual_rms_px.to_bits(),
            maps[0].residual_rms_px.to_bits()
        );
        assert_eq!(m.corners, maps[0].corners);
    }
}

/// The pattern mapping does not depend on what the process did before. OpenCV's
/// `findChessboardCornersSB` draws from the calling thread's random-number generator; the full
/// default session's 12 mm dataset, measured in one `run` after the 3 mm one, found 248 pattern
/// corners instead of the 247 it finds alone, and its angles moved by up to 0.002°. Here the
/// generator is left in other states before each search (as earlier searches leave it): the
/// corners, pose and residual are the same to the bit.
#[test]
fn the_pattern_mapping_does_not_depend_on_earlier_searches() {
    use tendon_bench::session::default::{default_datasets, DefaultParams, DefaultScale};
    let tmp = tempfile::tempdir().unwrap();
    let p = DefaultParams::new(DefaultScale::Full);
    let mut d = default_datasets(&p)
        .unwrap()
        .into_iter()
        .find(|d| d.name == "single-12mm")
        .unwrap();
    d.spec.frames.truncate(1);
    let (ds, frames) = render(&d.spec, &tmp.path().join("d12"));
    let gray = frames[0].gray().unwrap();
    let find = || BoardMap::find(&gray, &ds.camera, &ds.rig.pattern).unwrap();
    let first = find();
    for seed in [1, 7, 1234, -5, 99999] {
        opencv::core::set_rng_seed(seed).unwrap();
        let m = find();
        assert_eq!(m.corners, first.corners, "generator seeded {seed}");
        assert_eq!(m.pose, first.pose, "generator seeded {seed}");
        assert_eq!(m.residual_rms_px.to_bits(), first.residual_rms_px.to_bits());
    }
}
