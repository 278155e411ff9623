//! Demosaicing of a Bayer colour-filter mosaic (OpenCV's `cvtColor` Bayer conversions), for
//! the renderer's sensor model.
//!
//! # Conventions
//! - The mosaic is **RGGB**: the top-left 2 × 2 cell is R G / G B (OpenCV's `BayerRGGB`
//!   names, which describe the pattern from the top-left pixel).
//! - Samples are 16-bit (any bit depth ≤ 16 held in `u16`); the result is RGB, row-major, three
//!   `u16` per pixel, on the same scale.

use super::CvError;
use opencv::core::{Mat, Scalar, CV_16UC1, CV_8UC1};
use opencv::prelude::*;
use serde::Serialize;

/// Demosaicing algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Demosaic {
    /// Bilinear interpolation of each colour plane (`COLOR_BayerRGGB2RGB`): the zipper and
    /// colour fringes of the simplest camera pipelines.
    Bilinear,
    /// Edge-aware interpolation (`COLOR_BayerRGGB2RGB_EA`, interpolates along edges).
    EdgeAware,
    /// Variable number of gradients (`COLOR_BayerRGGB2RGB_VNG`); OpenCV runs it on 8-bit
    /// samples only, so the mosaic is rounded to 8 bits first.
    Vng,
}

/// Demosaics an RGGB mosaic of `width × height` 16-bit samples into RGB (three `u16` per
/// pixel, row-major, same scale).
pub fn demosaic_rggb(
    raw: &[u16],
    width: u32,
    height: u32,
    method: Demosaic,
) -> Result<Vec<u16>, CvError> {
    let (w, h) = (width as i32, height as i32);
    if raw.len() != (width as usize) * (height as usize) || w < 2 || h < 2 {
        return Err(CvError::Unexpected {
            operation: "demosaic",
            detail: format!("{} samples for a {width}×{height} mosaic", raw.len()),
        });
    }
    let eight = method == Demosaic::Vng;
    let typ = if eight { CV_8UC1 } else { CV_16UC1 };
    let mut m = Mat::new_rows_cols_with_default(h, w, typ, Scalar::all(0.0))
        .map_err(CvError::wrap("Mat::new (bayer)"))?;
    {
        let dst = m
            .data_bytes_mut()
            .map_err(CvError::wrap("Mat::data_bytes_mut"))?;
        if eight {
            for (d, s) in dst.iter_mut().zip(raw) {
                *d = ((*s as u32 + 128) >> 8).min(255) as u8;
            }
        } else {
            for (d, s) in dst.chunks_exact_mut(2).zip(raw) {
                d.copy_from_slice(&s.to_ne_bytes());
            }
        }
    }
    let code = match method {
        Demosaic::Bilinear => opencv::imgproc::COLOR_BayerRGGB2RGB,
        Demosaic::EdgeAware => opencv::imgproc::COLOR_BayerRGGB2RGB_EA,
        Demosaic::Vng => opencv::imgproc::COLOR_BayerRGGB2RGB_VNG,
    };
    let mut out = Mat::default();
    opencv::imgproc::cvt_color_def(&m, &mut out, code).map_err(CvError::wrap("cvtColor Bayer"))?;
    if !out.is_continuous() || out.channels() != 3 {
        return Err(CvError::Unexpected {
            operation: "cvtColor Bayer",
            detail: format!("type {}", out.typ()),
        });
    }
    let bytes = out.data_bytes().map_err(CvError::wrap("Mat::data_bytes"))?;
    Ok(if eight {
        bytes.iter().map(|b| (*b as u16) << 8).collect()
    } else {
        bytes
            .chunks_exact(2)
            .map(|b| u16::from_ne_bytes([b[0], b[1]]))
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat colour mosaicked RGGB comes back as that colour from every algorithm (away from
    /// the border), so the channel order and the pattern phase are right; a vertical edge
    /// between two colours stays where it was.
    #[test]
    fn flat_colours_and_edges_survive_demosaicing() {
        let (w, h) = (16u32, 12u32);
        let rgb = |x: u32| {
            if x < 8 {
                [40000u16, 20000, 5000]
            } else {
                [6000, 30000, 50000]
            }
        };
        let raw: Vec<u16> = (0..h)
            .flat_map(|y| {
                (0..w).map(move |x| {
                    let c = rgb(x);
                    match (y % 2, x % 2) {
                        (0, 0) => c[0],
                        (1, 1) => c[2],
                        _ => c[1],
                    }
                })
            })
            .collect();
        for m in [Demosaic::Bilinear, Demosaic::EdgeAware, Demosaic::Vng] {
            let out = demosaic_rggb(&raw, w, h, m).unwrap();
            let tol = if m == Demosaic::Vng { 300 } else { 2 };
            for (x, want) in [(3u32, rgb(3)), (12, rgb(12))] {
                let i = ((6 * w + x) * 3) as usize;
                for c in 0..3 {
                    let got = out[i + c] as i32;
                    assert!(
                        (got - want[c] as i32).abs() <= tol,
                        "{m:?} x = {x} channel {c}: {got} vs {}",
                        want[c]
                    );
                }
            }
        }
        assert!(demosaic_rggb(&raw[1..], w, h, Demosaic::Bilinear).is_err());
    }
}
