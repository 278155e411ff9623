//! `Mat` ⇄ `image` buffer conversions and the adapter's error type.

use image::{GrayImage, RgbImage};
use opencv::core::{Mat, Scalar, CV_8UC1, CV_8UC3};
use opencv::prelude::*;
use thiserror::Error;

/// An OpenCV call failed, or returned data the adapter cannot convert.
#[derive(Debug, Error)]
pub enum CvError {
    /// OpenCV raised an error.
    #[error("OpenCV {operation} failed: {message}")]
    OpenCv {
        /// The OpenCV function or step that failed (e.g. `"cornerSubPix"`).
        operation: &'static str,
        /// OpenCV's error message.
        message: String,
    },
    /// OpenCV returned data of a shape or type the adapter does not expect.
    #[error("unexpected OpenCV matrix from {operation}: {detail}")]
    Unexpected {
        /// The OpenCV function or step that returned it.
        operation: &'static str,
        /// What was unexpected.
        detail: String,
    },
}

impl CvError {
    /// Wraps an `opencv::Error` with the name of the operation that raised it.
    pub fn wrap(operation: &'static str) -> impl FnOnce(opencv::Error) -> CvError {
        move |e| CvError::OpenCv {
            operation,
            message: e.message,
        }
    }
}

/// An 8-bit grey image as a single-channel `Mat` (copied).
pub fn mat_from_gray(img: &GrayImage) -> Result<Mat, CvError> {
    let (w, h) = img.dimensions();
    let mut m = Mat::new_rows_cols_with_default(h as i32, w as i32, CV_8UC1, Scalar::all(0.0))
        .map_err(CvError::wrap("Mat::new (gray)"))?;
    m.data_bytes_mut()
        .map_err(CvError::wrap("Mat::data_bytes_mut"))?
        .copy_from_slice(img.as_raw());
    Ok(m)
}

/// An RGB image as a 3-channel **BGR** `Mat` (copied, channels swapped).
pub fn mat_from_rgb(img: &RgbImage) -> Result<Mat, CvError> {
    let (w, h) = img.dimensions();
    let mut m = Mat::new_rows_cols_with_default(h as i32, w as i32, CV_8UC3, Scalar::all(0.0))
        .map_err(CvError::wrap("Mat::new (bgr)"))?;
    let dst = m
        .data_bytes_mut()
        .map_err(CvError::wrap("Mat::data_bytes_mut"))?;
    for (d, s) in dst.chunks_exact_mut(3).zip(img.as_raw().chunks_exact(3)) {
        d[0] = s[2];
        d[1] = s[1];
        d[2] = s[0];
    }
    Ok(m)
}

fn continuous(m: &Mat, operation: &'static str) -> Result<Mat, CvError> {
    if m.is_continuous() {
        m.try_clone().map_err(CvError::wrap(operation))
    } else {
        let mut c = Mat::default();
        m.copy_to(&mut c).map_err(CvError::wrap(operation))?;
        Ok(c)
    }
}

/// A single-channel 8-bit `Mat` as a grey image.
pub fn gray_from_mat(m: &Mat) -> Result<GrayImage, CvError> {
    if m.typ() != CV_8UC1 {
        return Err(CvError::Unexpected {
            operation: "gray_from_mat",
            detail: format!("type {}", m.typ()),
        });
    }
    let m = continuous(m, "gray_from_mat")?;
    let bytes = m
        .data_bytes()
        .map_err(CvError::wrap("Mat::data_bytes"))?
        .to_vec();
    GrayImage::from_raw(m.cols() as u32, m.rows() as u32, bytes).ok_or(CvError::Unexpected {
        operation: "gray_from_mat",
        detail: "size mismatch".into(),
    })
}

/// A 3-channel 8-bit **BGR** `Mat` as an RGB image.
pub fn rgb_from_mat(m: &Mat) -> Result<RgbImage, CvError> {
    if m.typ() != CV_8UC3 {
        return Err(CvError::Unexpected {
            operation: "rgb_from_mat",
            detail: format!("type {}", m.typ()),
        });
    }
    let m = continuous(m, "rgb_from_mat")?;
    let src = m.data_bytes().map_err(CvError::wrap("Mat::data_bytes"))?;
    let mut rgb = Vec::with_capacity(src.len());
    for s in src.chunks_exact(3) {
        rgb.extend_from_slice(&[s[2], s[1], s[0]]);
    }
    RgbImage::from_raw(m.cols() as u32, m.rows() as u32, rgb).ok_or(CvError::Unexpected {
        operation: "rgb_from_mat",
        detail: "size mismatch".into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_keep_pixels_and_channel_order() {
        let g = GrayImage::from_fn(7, 5, |x, y| image::Luma([(x * 10 + y) as u8]));
        assert_eq!(gray_from_mat(&mat_from_gray(&g).unwrap()).unwrap(), g);
        let c = RgbImage::from_fn(4, 3, |x, y| image::Rgb([x as u8, y as u8, 200]));
        let m = mat_from_rgb(&c).unwrap();
        // OpenCV side is BGR: first byte is blue.
        assert_eq!(m.data_bytes().unwrap()[0], 200);
        assert_eq!(rgb_from_mat(&m).unwrap(), c);
    }
}
