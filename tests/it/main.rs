//! Every integration test in one binary, so that OpenCV is linked once: one module per area,
//! shared helpers in `util` (the binary, CSV rows, folders), `calib_fixtures` (the bundled
//! calibration photos and files) and `browser` (headless Chromium).
//!
//! Run one area with `cargo test --test it calibrate_opencv::`.

mod browser;
mod calib_fixtures;
mod util;

mod calibrate_bad_input;
mod calibrate_gross;
mod calibrate_opencv;
mod calibrate_synthetic;
mod calibrate_targets;
mod calibrate_uncertainty;
mod capture;
mod cli_conventions;
mod cli_kinematics;
mod cli_model;
mod code_shape;
mod derivatives;
mod fuzz_parsers;
mod kinematics;
mod measure_cli;
mod mechanics_tables;
mod modulus;
mod output_safety;
mod paper_data;
mod print_model;
mod print_model_reference;
mod report_browser;
mod run_session;
mod sensor_render;
mod undistort;
