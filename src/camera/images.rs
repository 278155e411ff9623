//! Loading view images from disk with a per-file verdict (readable, not an image, truncated,
//! undecodable). Decoding goes through OpenCV's `imdecode`, so pixels are exactly what
//! OpenCV's own `imread` gives; the format sniffing and the truncation check are here because
//! OpenCV silently decodes a truncated JPEG into a picture with a smeared bottom.

use crate::cv;
use image::{GrayImage, ImageFormat};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// File extensions taken as images when a folder is scanned (case-insensitive).
pub const IMAGE_EXTENSIONS: &[&str] = &[
    "jpg", "jpeg", "png", "bmp", "tif", "tiff", "pgm", "ppm", "pnm", "webp",
];

/// Why a file could not be used as an image.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ImageLoadError {
    /// The file could not be read.
    #[error("{path}: cannot read: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        message: String,
    },
    /// The content is no image format known to the `image` crate's sniffing.
    #[error("{path}: not an image (content is no known image format)")]
    NotAnImage {
        /// The file.
        path: PathBuf,
    },
    /// A JPEG without an end-of-image marker after its last scan, or a PNG without `IEND`.
    #[error("{path}: truncated {format} file ({bytes} bytes, no end marker)")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// The format detected: `"JPEG"` or `"PNG"`.
        format: &'static str,
        /// The file's length (bytes).
        bytes: usize,
    },
    /// OpenCV's `imdecode` returned no image.
    #[error("{path}: corrupt image: OpenCV cannot decode it")]
    Undecodable {
        /// The file.
        path: PathBuf,
    },
    /// OpenCV raised an error while decoding.
    #[error("{path}: OpenCV error: {message}")]
    OpenCv {
        /// The file.
        path: PathBuf,
        /// OpenCV's error.
        message: String,
    },
}

pub use crate::cv::Picture;

/// True when the path's extension is one of [`IMAGE_EXTENSIONS`].
pub fn has_image_extension(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| IMAGE_EXTENSIONS.iter().any(|x| x.eq_ignore_ascii_case(e)))
}

/// Regular, non-hidden files with an image extension directly in `dir`, sorted by name, and
/// the number of other files ignored.
pub fn list_photos(dir: &Path) -> std::io::Result<(Vec<PathBuf>, usize)> {
    let files = crate::input::walk::files(dir, crate::input::walk::Descend::No)?;
    let (images, other): (Vec<PathBuf>, Vec<PathBuf>) = files
        .iter()
        .map(|f| dir.join(f))
        .partition(|p| has_image_extension(p));
    Ok((images, other.len()))
}

/// Reads and checks the bytes of an image file.
fn read_checked(path: &Path) -> Result<Vec<u8>, ImageLoadError> {
    let bytes = std::fs::read(path).map_err(|e| ImageLoadError::Io {
        path: path.into(),
        message: e.to_string(),
    })?;
    let format = image::guess_format(&bytes)
        .map_err(|_| ImageLoadError::NotAnImage { path: path.into() })?;
    let truncated = |format| ImageLoadError::Truncated {
        path: path.into(),
        format,
        bytes: bytes.len(),
    };
    match format {
        ImageFormat::Jpeg if !jpeg_complete(&bytes) => Err(truncated("JPEG")),
        ImageFormat::Png if !png_complete(&bytes) => Err(truncated("PNG")),
        _ => Ok(bytes),
    }
}

/// A JPEG is complete when an end-of-image marker (FF D9) follows its last start-of-scan
/// (FF DA). Inside entropy-coded data FF is always stuffed (FF 00), so the pair only occurs as
/// a marker; a thumbnail's EOI comes before the main image's SOS and does not count.
fn jpeg_complete(b: &[u8]) -> bool {
    let last_sos = b.windows(2).rposition(|w| w == [0xFF, 0xDA]);
    match last_sos {
        Some(i) => b[i..].windows(2).any(|w| w == [0xFF, 0xD9]),
        None => false,
    }
}

/// A PNG is complete when its IEND chunk is present.
fn png_complete(b: &[u8]) -> bool {
    b.len() >= 12 && b.windows(4).rev().take(64).any(|w| w == b"IEND")
}

/// Loads an image as 8-bit grey (OpenCV's `IMREAD_GRAYSCALE`).
pub fn load_gray(path: &Path) -> Result<GrayImage, ImageLoadError> {
    let bytes = read_checked(path)?;
    cv::decode_gray(&bytes)
        .map_err(|e| ImageLoadError::OpenCv {
            path: path.into(),
            message: e.to_string(),
        })?
        .ok_or_else(|| ImageLoadError::Undecodable { path: path.into() })
}

/// Loads an image keeping grey pictures grey and colour pictures colour.
pub fn load_picture(path: &Path) -> Result<Picture, ImageLoadError> {
    let bytes = read_checked(path)?;
    let err = |e: cv::CvError| ImageLoadError::OpenCv {
        path: path.into(),
        message: e.to_string(),
    };
    cv::decode_any(&bytes)
        .map_err(err)?
        .ok_or_else(|| ImageLoadError::Undecodable { path: path.into() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truncation_and_format_checks() {
        let img = GrayImage::from_fn(32, 16, |x, y| image::Luma([(x * 7 + y * 3) as u8]));
        let dir = tempfile::tempdir().unwrap();
        let jpg = dir.path().join("a.jpg");
        img.save(&jpg).unwrap();
        assert_eq!(load_gray(&jpg).unwrap().dimensions(), (32, 16));
        let bytes = std::fs::read(&jpg).unwrap();
        let cut = dir.path().join("cut.jpg");
        std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
        assert!(matches!(
            load_gray(&cut),
            Err(ImageLoadError::Truncated { format: "JPEG", .. })
        ));
        let png = dir.path().join("b.png");
        img.save(&png).unwrap();
        let pb = std::fs::read(&png).unwrap();
        std::fs::write(&png, &pb[..pb.len() - 20]).unwrap();
        assert!(matches!(
            load_gray(&png),
            Err(ImageLoadError::Truncated { format: "PNG", .. })
        ));
        let txt = dir.path().join("notes.jpg");
        std::fs::write(&txt, "hello").unwrap();
        let e = load_gray(&txt).unwrap_err();
        assert!(e.to_string().contains("notes.jpg: not an image"), "{e}");
        assert!(matches!(
            load_gray(&dir.path().join("missing.png")),
            Err(ImageLoadError::Io { .. })
        ));
        assert!(matches!(load_picture(&jpg), Ok(Picture::Gray(_))));
    }
}
