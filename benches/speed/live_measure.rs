//! Live speed: measuring one 1280×720 frame once the pattern is known (decode excluded), on one
//! core (OpenCV limited to one thread, no rayon), so a camera at 30 frames/s can be followed by
//! `capture`. Target ≤ 33 ms per frame. Besides the whole `measure_frame`, the per-stage split
//! of the same call is printed (white balance and pattern check, coarse marker search, centre
//! lines, pixel → mm mapping and arc fits, chain refit), averaged over the rendered frames.
//!
//! The frames: a synthetic three-joint module (6 mm joints, red/green/blue, 13.3 px/mm,
//! moderate photometric noise, JPEG 90) rendered once into target/tmp.

use criterion::{criterion_group, Criterion};
use std::time::Duration;
use tendon_bench::measure::{
    decode_frame, measure_frame, measure_frame_timed, BoardMap, MeasureSettings, Setup,
};
use tendon_bench::output::{OutDir, Policy};
use tendon_bench::synth::bench::{
    moderate_photometric, write_bench_dataset, BenchFrame, BenchJoint, BenchSpec,
};

fn setup_and_frames() -> (Setup, Vec<tendon_bench::cv::imgproc::Frame>) {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("live-measure-1280x720");
    if !dir.join("manifest.csv").is_file() {
        let _ = std::fs::remove_dir_all(&dir);
        let joints = ["red", "green", "blue"]
            .iter()
            .map(|c| BenchJoint {
                length_mm: 6.0,
                marker_length_mm: 6.0,
                colour: c.to_string(),
            })
            .collect();
        let mut spec = BenchSpec::new(joints, 7);
        spec.width_px = 1280;
        spec.height_px = 720;
        spec.px_per_mm = 20.0 * 1280.0 / 1920.0;
        for (i, t) in [3.0, 4.0, 5.0, 6.0].iter().enumerate() {
            let a = 8.0 + 4.0 * i as f64;
            spec.frames.push(BenchFrame {
                tension_n: *t,
                case: 1,
                angles_deg: vec![a, a * 0.9, a * 0.8],
                rotation_deg: 0.0,
                occlude: None,
                photometric: moderate_photometric(i as u64 + 11),
                jpeg_quality: Some(90),
            });
        }
        let out = OutDir::open(&dir, &[], "synth", Policy::Fresh, true).expect("output folder");
        write_bench_dataset(&spec, &out).expect("render");
    }
    let (ds, problems) = tendon_bench::dataset::check(&dir, tendon_bench::camera::read_camera);
    let ds = ds.unwrap_or_else(|| panic!("{problems:?}"));
    let frames: Vec<_> = ds
        .frames
        .iter()
        .map(|f| decode_frame(&std::fs::read(ds.root.join(&f.frame)).unwrap()).unwrap())
        .collect();
    let board = BoardMap::find(&frames[0].gray().unwrap(), &ds.camera, &ds.rig.pattern).unwrap();
    let setup = Setup {
        rig: ds.rig.clone(),
        board,
        settings: MeasureSettings::default(),
    };
    (setup, frames)
}

fn bench(c: &mut Criterion) {
    tendon_bench::cv::set_threads(1);
    let (setup, frames) = setup_and_frames();
    // The per-stage split, averaged over 20 passes over the frames.
    let mut total = tendon_bench::measure::StageTimes::default();
    let mut n = 0u32;
    for _ in 0..20 {
        for f in &frames {
            let (r, t) = measure_frame_timed(&setup, f);
            // Timings of failed joints would measure the wrong work.
            for j in r.expect("frame measured") {
                assert!(
                    j.arc.status != tendon_bench::fit::ArcStatus::Failed
                        && j.arc.bend_deg.is_finite(),
                    "joint {} failed: {:?}",
                    j.joint,
                    j.arc.reason
                );
            }
            total.add(&t);
            n += 1;
        }
    }
    eprintln!("live_measure stage split (mean of {n} frames, 1280x720, one thread):");
    for (name, d) in total.named() {
        eprintln!("  {name:<28} {:>8.2} ms", d.as_secs_f64() * 1e3 / n as f64);
    }
    let mut g = c.benchmark_group("live_measure");
    g.measurement_time(Duration::from_secs(10));
    let mut i = 0;
    g.bench_function("measure_frame_1280x720_3_joints", |b| {
        b.iter(|| {
            i = (i + 1) % frames.len();
            measure_frame(&setup, &frames[i]).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
