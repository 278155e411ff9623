//! One frame of the default session (`tendon-bench run` without --session): the three-joint
//! 6 mm dataset (Table 4.5), 1280×720 at 24 px/mm, 3×3 adaptive supersampling, moderate
//! photometry, JPEG 90. Stages, each timed alone: the board's backdrop (once per dataset), the
//! linear render of a frame over the backdrop, the same frame rendered in full (the renderer
//! without the backdrop), photometric development (illumination, blur, noise, quantisation) and
//! the JPEG encoding. Threads: rayon's default (all cores).

use criterion::{criterion_group, Criterion};
use std::time::Duration;
use tendon_bench::session::default::{default_datasets, DefaultParams, DefaultScale};
use tendon_bench::synth::bench::BenchRenderer;
use tendon_bench::synth::render_with;

fn bench(c: &mut Criterion) {
    let datasets = default_datasets(&DefaultParams::new(DefaultScale::Full)).expect("datasets");
    let d = datasets
        .iter()
        .find(|d| d.name == "three-joint-6mm")
        .expect("three-joint-6mm in the default session");
    let spec = &d.spec;
    // The frame with the largest bends (the module's widest footprint).
    let i = (0..spec.frames.len())
        .max_by(|&a, &b| {
            let s = |k: usize| {
                spec.frames[k]
                    .angles_deg
                    .iter()
                    .map(|x| x.abs())
                    .sum::<f64>()
            };
            s(a).total_cmp(&s(b))
        })
        .unwrap_or(0);
    let r = BenchRenderer::new(spec).expect("renderer");
    let lin = r.linear(i).expect("render");
    let rgb = r.develop(i, &lin).expect("develop");
    let share = r.module_pixels(i).iter().filter(|x| **x).count() as f64 / lin.pixels.len() as f64;
    println!(
        "frame {} of {}: {:.1} % of the pixels redrawn over the backdrop",
        i + 1,
        d.name,
        100.0 * share
    );
    let mut g = c.benchmark_group("render_frame_1280x720");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    g.bench_function("backdrop (once per dataset)", |b| {
        b.iter(|| BenchRenderer::new(spec).expect("renderer"))
    });
    g.bench_function("linear over backdrop", |b| {
        b.iter(|| r.linear(i).expect("render"))
    });
    g.bench_function("linear full render", |b| {
        b.iter(|| render_with(&r.scene(i), r.rays(), r.pose()))
    });
    g.bench_function("develop (photometric)", |b| {
        b.iter(|| r.develop(i, &lin).expect("develop"))
    });
    g.bench_function("encode (JPEG 90)", |b| {
        b.iter(|| r.encode(i, &rgb).expect("encode"))
    });
    g.bench_function("whole frame", |b| b.iter(|| r.frame(i).expect("frame")));
    g.finish();
}

criterion_group!(benches, bench);
