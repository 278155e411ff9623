//! Loading view images from disk with a per-file verdict (readable, not an image, truncated,
//! undecodable). Decoding goes through OpenCV's `imdecode`, so pixels are exactly what
//! OpenCV's own `imread` gives; the format sniffing and the truncation check are here because
//! OpenCV silently decodes a truncated JPEG into a picture with a smeared bottom, and libpng
//! prints its own `libpng error: …` line on stderr for a PNG whose chunks run past the end (the
//! chunk walk here finds that first). A 16-bit PNG whose values stay below 4096 (10- or 12-bit
//! data) becomes 16 or fewer grey levels in OpenCV's 8-bit conversion (value / 256) and is not
//! used for calibration ([`ImageLoadError::LowRange`]).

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
    /// A JPEG without an end-of-image marker after its last scan, or a PNG whose chunks run
    /// past the end of the file or stop before `IEND`.
    #[error("{path}: truncated {format} file ({bytes} bytes, {detail})")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// The format detected: `"JPEG"` or `"PNG"`.
        format: &'static str,
        /// The file's length (bytes).
        bytes: usize,
        /// What is missing.
        detail: String,
    },
    /// A 16-bit PNG whose values stay below 4096: OpenCV's 8-bit grey (value / 256) keeps only
    /// `levels` grey levels.
    #[error("{path}: 16-bit PNG whose values stay below 4096 (10- or 12-bit data?): OpenCV's 8-bit conversion (value / 256) leaves {levels} grey levels, too few to locate corners; not used — save the image as 8-bit or scale its values to the 16-bit range")]
    LowRange {
        /// The file.
        path: PathBuf,
        /// Grey levels left in the 8-bit image (its largest value + 1).
        levels: u32,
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
    let truncated = |format, detail: String| ImageLoadError::Truncated {
        path: path.into(),
        format,
        bytes: bytes.len(),
        detail,
    };
    match format {
        ImageFormat::Jpeg if !jpeg_complete(&bytes) => Err(truncated(
            "JPEG",
            "no end-of-image marker after its last scan".into(),
        )),
        ImageFormat::Png => match png_chunks(&bytes) {
            Err(detail) => Err(truncated("PNG", detail)),
            Ok(()) => Ok(bytes),
        },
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

/// Walks a PNG's chunks (length, type, data, CRC) from the signature to `IEND`; why not, when a
/// chunk runs past the end of the file or the file ends before `IEND`.
fn png_chunks(b: &[u8]) -> Result<(), String> {
    let mut at = 8;
    while at + 8 <= b.len() {
        let len = u32::from_be_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]]) as usize;
        let kind = String::from_utf8_lossy(&b[at + 4..at + 8]).into_owned();
        let end = at.saturating_add(12).saturating_add(len);
        if end > b.len() {
            return Err(format!(
                "chunk {kind} at byte {at} needs {len} bytes of data, the file ends before"
            ));
        }
        if kind == "IEND" {
            return Ok(());
        }
        at = end;
    }
    Err("no IEND chunk".into())
}

/// A PNG's bit depth (IHDR), when the bytes are a PNG.
fn png_bit_depth(b: &[u8]) -> Option<u8> {
    (b.len() > 24 && &b[12..16] == b"IHDR").then(|| b[24])
}

/// Loads an image as 8-bit grey (OpenCV's `IMREAD_GRAYSCALE`).
/// A 16-bit PNG whose values stay below 4096 is refused ([`ImageLoadError::LowRange`]).
pub fn load_gray(path: &Path) -> Result<GrayImage, ImageLoadError> {
    let bytes = read_checked(path)?;
    let img = cv::decode_gray(&bytes)
        .map_err(|e| ImageLoadError::OpenCv {
            path: path.into(),
            message: e.to_string(),
        })?
        .ok_or_else(|| ImageLoadError::Undecodable { path: path.into() })?;
    if image::guess_format(&bytes).ok() == Some(ImageFormat::Png)
        && png_bit_depth(&bytes) == Some(16)
    {
        // OpenCV keeps the high byte: an 8-bit maximum below 16 is a 16-bit one below 4096.
        let top = img.pixels().map(|p| p.0[0]).max().unwrap_or(0);
        if top < 16 {
            return Err(ImageLoadError::LowRange {
                path: path.into(),
                levels: u32::from(top) + 1,
            });
        }
    }
    Ok(img)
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

    #[test]
    fn png_chunks_past_the_end_and_low_range_16_bit_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let img = GrayImage::from_fn(64, 48, |x, y| image::Luma([(x * 3 + y * 5) as u8]));
        let png = dir.path().join("a.png");
        img.save(&png).unwrap();
        // The middle cut out, the IEND chunk kept: the IDAT chunk runs past the end.
        let b = std::fs::read(&png).unwrap();
        let mut cut = b[..b.len() / 2].to_vec();
        cut.extend_from_slice(&b[b.len() - 12..]);
        std::fs::write(&png, &cut).unwrap();
        let e = load_gray(&png).unwrap_err();
        assert!(
            matches!(&e, ImageLoadError::Truncated { format: "PNG", detail, .. } if detail.starts_with("chunk IDAT at byte")),
            "{e}"
        );
        // 10-bit data (0…1020) in a 16-bit PNG: 4 grey levels after OpenCV's conversion.
        let ten = image::ImageBuffer::<image::Luma<u16>, _>::from_fn(64, 48, |x, y| {
            image::Luma([((x * 16 + y * 4) as u16).min(1020)])
        });
        let p10 = dir.path().join("ten.png");
        ten.save(&p10).unwrap();
        let e = load_gray(&p10).unwrap_err();
        assert_eq!(
            e,
            ImageLoadError::LowRange {
                path: p10.clone(),
                levels: 4
            }
        );
        assert!(e.to_string().contains("ten.png: 16-bit PNG"), "{e}");
        // Values reaching 4096 (17 levels) are used, as OpenCV converts them (value / 256); 4095
        // would be refused.
        let full = image::ImageBuffer::<image::Luma<u16>, _>::from_fn(64, 48, |x, _| {
            image::Luma([(x * 66) as u16])
        });
        full.save(&p10).unwrap();
        let g = load_gray(&p10).unwrap();
        assert_eq!(g.get_pixel(63, 0).0[0], (63 * 66 / 256) as u8);
    }
}
