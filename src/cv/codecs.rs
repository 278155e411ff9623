//! imgcodecs calls: decoding and encoding image files in memory.
//!
//! Files are read and written by the caller (so errors name the path and writes stay atomic);
//! this adapter only turns bytes into pictures and back.

use super::convert::{gray_from_mat, mat_from_gray, mat_from_rgb, rgb_from_mat};
use super::CvError;
use image::{GrayImage, RgbImage};
use opencv::core::{Mat, Vector};
use opencv::imgcodecs;
use opencv::prelude::*;

fn decode(bytes: &[u8], flags: i32) -> Result<Option<Mat>, CvError> {
    let buf = Vector::<u8>::from_slice(bytes);
    let m = imgcodecs::imdecode(&buf, flags).map_err(CvError::wrap("imdecode"))?;
    Ok((!m.empty()).then_some(m))
}

/// `imdecode(IMREAD_GRAYSCALE)` — what `imread(path, 0)` gives; `None` when OpenCV cannot
/// decode the bytes.
pub fn decode_gray(bytes: &[u8]) -> Result<Option<GrayImage>, CvError> {
    decode(bytes, imgcodecs::IMREAD_GRAYSCALE)?
        .map(|m| gray_from_mat(&m))
        .transpose()
}

/// `imdecode(IMREAD_COLOR)` as RGB; `None` when OpenCV cannot decode the bytes.
pub fn decode_rgb(bytes: &[u8]) -> Result<Option<RgbImage>, CvError> {
    decode(bytes, imgcodecs::IMREAD_COLOR)?
        .map(|m| rgb_from_mat(&m))
        .transpose()
}

fn encode(ext: &str, m: &Mat) -> Result<Vec<u8>, CvError> {
    let mut buf = Vector::<u8>::new();
    let ok =
        imgcodecs::imencode(ext, m, &mut buf, &Vector::new()).map_err(CvError::wrap("imencode"))?;
    if !ok {
        return Err(CvError::Unexpected {
            operation: "imencode",
            detail: format!("no encoder for '{ext}'"),
        });
    }
    Ok(buf.to_vec())
}

/// Encodes by extension (`".png"`, `".jpg"`, …) with OpenCV's default quality.
pub fn encode_rgb(ext: &str, img: &RgbImage) -> Result<Vec<u8>, CvError> {
    encode(ext, &mat_from_rgb(img)?)
}

/// Grey version of [`encode_rgb`].
pub fn encode_gray(ext: &str, img: &GrayImage) -> Result<Vec<u8>, CvError> {
    encode(ext, &mat_from_gray(img)?)
}

/// A decoded picture, grey or colour as stored.
#[derive(Debug, Clone, PartialEq)]
pub enum Picture {
    /// An 8-bit grey picture.
    Gray(GrayImage),
    /// An 8-bit colour picture (RGB order).
    Rgb(RgbImage),
}

impl Picture {
    /// (width, height) in px.
    pub fn dimensions(&self) -> (u32, u32) {
        match self {
            Picture::Gray(g) => g.dimensions(),
            Picture::Rgb(c) => c.dimensions(),
        }
    }
}

/// `imdecode(IMREAD_ANYCOLOR)`: grey files stay grey, colour files become RGB.
pub fn decode_any(bytes: &[u8]) -> Result<Option<Picture>, CvError> {
    let Some(m) = decode(bytes, imgcodecs::IMREAD_ANYCOLOR)? else {
        return Ok(None);
    };
    match m.channels() {
        1 => Ok(Some(Picture::Gray(gray_from_mat(&m)?))),
        3 => Ok(Some(Picture::Rgb(rgb_from_mat(&m)?))),
        n => Err(CvError::Unexpected {
            operation: "imdecode",
            detail: format!("{n} channels"),
        }),
    }
}
