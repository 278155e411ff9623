//! `dataset check --decode`: every frame decoded (a truncated JPEG passes the file check but
//! not this one) and its size compared with the calibration's; without `--decode`, the size in
//! each frame's header ([`header_check`]: a few bytes per file).

use super::frame::decode_frame;
use crate::dataset::{Dataset, Problem, Severity};
use rayon::prelude::*;

/// One problem (of manifest.csv, at the frame's line) per frame for which `check` gives a
/// message, in manifest order; the frames are checked in parallel.
fn frame_problems(
    ds: &Dataset,
    check: impl Fn(&std::path::Path) -> Option<String> + Sync,
) -> Vec<Problem> {
    let manifest = ds.root.join("manifest.csv");
    let mut out: Vec<Problem> = ds
        .frames
        .par_iter()
        .filter_map(|e| {
            let m = check(&ds.root.join(&e.frame))?;
            Some(Problem::new(
                Severity::Item,
                &manifest,
                Some(e.line),
                Some(&e.frame),
                m,
            ))
        })
        .collect();
    out.sort_by_key(|p| p.line);
    out
}

/// One problem per frame that cannot be decoded or whose size differs from the calibration's.
pub fn decode_check(ds: &Dataset) -> Vec<Problem> {
    let (cw, ch) = (ds.camera.width_px, ds.camera.height_px);
    frame_problems(ds, |path| {
        let bytes = match std::fs::read(path) {
            Ok(b) => b,
            Err(err) => return Some(format!("cannot read: {err}")),
        };
        match decode_frame(&bytes) {
            Err(err) => Some(format!("does not decode: {err}")),
            Ok(f) if (f.width(), f.height()) != (cw, ch) => Some(format!(
                "frame is {}×{} px but the calibration is for {cw}×{ch} px",
                f.width(),
                f.height()
            )),
            Ok(_) => None,
        }
    })
}

/// One problem per frame whose header gives a size that is not the calibration's (for a JPEG
/// in either orientation: its EXIF orientation may turn it, which only decoding tells). Frames
/// whose header cannot be read are left to `--decode`.
pub fn header_check(ds: &Dataset) -> Vec<Problem> {
    let (cw, ch) = (ds.camera.width_px, ds.camera.height_px);
    frame_problems(ds, |path| {
        let (w, h) = image::image_dimensions(path).ok()?;
        // Only a JPEG's EXIF orientation turns a frame; other formats are as stored.
        let jpeg = path
            .extension()
            .is_some_and(|x| matches!(x.to_string_lossy().to_lowercase().as_str(), "jpg" | "jpeg"));
        if (w, h) == (cw, ch) || (jpeg && (h, w) == (cw, ch)) {
            return None;
        }
        Some(format!(
            "frame is {w}×{h} px (its header) but the calibration is for {cw}×{ch} px"
        ))
    })
}
