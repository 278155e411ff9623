//! The criterion benchmarks, in one target so the test suite links them once
//! (`cargo bench --bench speed`; a regular expression after `--` selects benchmarks by name, e.g.
//! `cargo bench --bench speed -- live_measure`):
//!
//! - [`mechanics`]: the models' speed targets (M_R, virtual-work solve and sweep);
//! - [`kinematics`]: FK, IK and the wall grid;
//! - [`arc_fits`]: circle fits of one marker and the vertebra chain refit;
//! - [`live_measure`]: one 1280×720 frame measured on one core;
//! - [`render`]: one default-session frame rendered, by stage.

use criterion::criterion_main;

mod arc_fits;
mod kinematics;
mod live_measure;
mod mechanics;
mod render;

criterion_main!(
    mechanics::benches,
    kinematics::benches,
    arc_fits::benches,
    arc_fits::chain,
    live_measure::benches,
    render::benches
);
