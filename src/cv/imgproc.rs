//! Decoding frames and the image operations of the measurement (blur, grey conversion).

use super::CvError;
use image::GrayImage;
use nalgebra::Point2;
use opencv::core::{Mat, Rect, Size, Vector, BORDER_REPLICATE};
use opencv::prelude::*;

/// A rectangle of a frame as (x, y, width, height), px.
pub type RectXywhPx = (i32, i32, i32, i32);

/// A decoded 8-bit colour frame. The pixels stay in OpenCV's buffer (no copy after decoding);
/// they are exposed as plain bytes in **BGR** order, row-major, 3 bytes per pixel.
pub struct Frame {
    mat: Mat,
}

impl Frame {
    /// A frame from an 8-bit BGR matrix (a decoded image or a video frame), made continuous.
    pub(crate) fn from_bgr_mat(mat: Mat) -> Result<Frame, CvError> {
        if mat.typ() != opencv::core::CV_8UC3 {
            return Err(CvError::Unexpected {
                operation: "frame",
                detail: format!("unexpected matrix type {} (8-bit BGR expected)", mat.typ()),
            });
        }
        let mat = if mat.is_continuous() {
            mat
        } else {
            mat.try_clone().map_err(CvError::wrap("Mat::clone"))?
        };
        Ok(Frame { mat })
    }

    /// The frame encoded by extension (`".png"`, `".jpg"`), lossless for PNG.
    pub fn encode(&self, ext: &str) -> Result<Vec<u8>, CvError> {
        let mut buf = Vector::<u8>::new();
        let ok = opencv::imgcodecs::imencode(ext, &self.mat, &mut buf, &Vector::new())
            .map_err(CvError::wrap("imencode"))?;
        if !ok {
            return Err(CvError::Unexpected {
                operation: "imencode",
                detail: format!("no encoder for '{ext}'"),
            });
        }
        Ok(buf.to_vec())
    }

    /// Width (px).
    pub fn width(&self) -> u32 {
        self.mat.cols() as u32
    }
    /// Height (px).
    pub fn height(&self) -> u32 {
        self.mat.rows() as u32
    }
    /// BGR bytes, row-major (`3·width` bytes per row).
    pub fn bgr(&self) -> &[u8] {
        // imdecode returns a continuous CV_8UC3 matrix (checked in `decode`).
        self.mat.data_bytes().unwrap_or(&[])
    }
    /// Luma (OpenCV's BGR→GRAY weights) as a grey image.
    pub fn gray(&self) -> Result<GrayImage, CvError> {
        let mut g = Mat::default();
        opencv::imgproc::cvt_color_def(&self.mat, &mut g, opencv::imgproc::COLOR_BGR2GRAY)
            .map_err(CvError::wrap("cvtColor"))?;
        super::gray_from_mat(&g)
    }
    /// BGR bytes of the rectangle (x, y, w, h), smoothed by a Gaussian of `sigma_px`
    /// (0 = no smoothing); the rectangle is clipped to the frame. Returns the clipped rectangle
    /// and its bytes.
    pub fn region_bgr(
        &self,
        x: i32,
        y: i32,
        w: i32,
        h: i32,
        sigma_px: f64,
    ) -> Result<(RectXywhPx, Vec<u8>), CvError> {
        let x0 = x.max(0);
        let y0 = y.max(0);
        let x1 = (x + w).min(self.mat.cols());
        let y1 = (y + h).min(self.mat.rows());
        if x1 <= x0 || y1 <= y0 {
            return Ok(((x0, y0, 0, 0), Vec::new()));
        }
        let r = Rect::new(x0, y0, x1 - x0, y1 - y0);
        let roi = Mat::roi(&self.mat, r).map_err(CvError::wrap("Mat::roi"))?;
        let mut out = Mat::default();
        if sigma_px > 0.0 {
            opencv::imgproc::gaussian_blur(
                &roi,
                &mut out,
                Size::new(0, 0),
                sigma_px,
                sigma_px,
                BORDER_REPLICATE,
            )
            .map_err(CvError::wrap("GaussianBlur"))?;
        } else {
            roi.copy_to(&mut out)
                .map_err(CvError::wrap("Mat::copy_to"))?;
        }
        let bytes = out
            .data_bytes()
            .map_err(CvError::wrap("Mat::data_bytes"))?
            .to_vec();
        Ok(((x0, y0, x1 - x0, y1 - y0), bytes))
    }
}

/// Decodes an encoded image (JPEG, PNG, …) into a colour frame.
pub fn decode(bytes: &[u8]) -> Result<Frame, CvError> {
    let buf = Vector::<u8>::from_slice(bytes);
    let mat = opencv::imgcodecs::imdecode(&buf, opencv::imgcodecs::IMREAD_COLOR)
        .map_err(CvError::wrap("imdecode"))?;
    if mat.empty() {
        return Err(CvError::Unexpected {
            operation: "imdecode",
            detail: "not a decodable image".into(),
        });
    }
    if mat.typ() != opencv::core::CV_8UC3 || !mat.is_continuous() {
        return Err(CvError::Unexpected {
            operation: "imdecode",
            detail: format!("unexpected matrix type {}", mat.typ()),
        });
    }
    Ok(Frame { mat })
}

/// Decodes only (the benchmark's baseline): returns the pixel count.
pub fn decode_only(bytes: &[u8]) -> Result<usize, CvError> {
    let f = decode(bytes)?;
    Ok((f.width() * f.height()) as usize)
}

/// Frame from an RGB image (for tests and the renderer).
pub fn frame_from_rgb(img: &image::RgbImage) -> Result<Frame, CvError> {
    Ok(Frame {
        mat: super::mat_from_rgb(img)?,
    })
}

/// JPEG encoding by OpenCV (libjpeg) at `quality` 1–100, chroma subsampled 4:2:0
/// (libjpeg's default).
pub fn encode_jpeg_rgb(img: &image::RgbImage, quality: i32) -> Result<Vec<u8>, CvError> {
    let m = super::mat_from_rgb(img)?;
    let mut buf = Vector::<u8>::new();
    let params = Vector::<i32>::from_slice(&[opencv::imgcodecs::IMWRITE_JPEG_QUALITY, quality]);
    opencv::imgcodecs::imencode(".jpg", &m, &mut buf, &params)
        .map_err(CvError::wrap("imencode"))?;
    Ok(buf.to_vec())
}

/// True when `bytes` look like a JPEG (SOI marker) without its end-of-image marker: a
/// truncated file, which libjpeg would otherwise decode with a grey bottom and a warning.
pub fn jpeg_truncated(bytes: &[u8]) -> bool {
    if bytes.len() < 4 || bytes[0] != 0xFF || bytes[1] != 0xD8 {
        return false;
    }
    let mut end = bytes.len();
    while end > 2 && bytes[end - 1] == 0 {
        end -= 1;
    }
    !(bytes[end - 2] == 0xFF && bytes[end - 1] == 0xD9)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlay_text_is_ascii() {
        assert_eq!(
            hershey_text("±0.45° (1σ) > 3× limit; joints 1–2"),
            "+/-0.45 deg (1sigma) > 3x limit; joints 1-2"
        );
    }

    #[test]
    fn decodes_and_detects_truncation() {
        let img = image::RgbImage::from_fn(64, 48, |x, y| {
            image::Rgb([(x * 4) as u8, (y * 5) as u8, 128])
        });
        let jpg = encode_jpeg_rgb(&img, 95).unwrap();
        assert!(!jpeg_truncated(&jpg));
        let f = decode(&jpg).unwrap();
        assert_eq!((f.width(), f.height()), (64, 48));
        // BGR order: blue channel first, ≈ 128 everywhere.
        assert!((f.bgr()[0] as i32 - 128).abs() < 6);
        assert!(jpeg_truncated(&jpg[..jpg.len() / 2]));
        assert!(decode(b"not an image").is_err());
        let ((x, y, w, h), b) = f.region_bgr(-5, 40, 20, 20, 0.8).unwrap();
        assert_eq!((x, y, w, h), (0, 40, 15, 8));
        assert_eq!(b.len(), 15 * 8 * 3);
    }
}

/// What an overlay shows: dots, polylines and text lines, colours as RGB.
#[derive(Debug, Clone, Default)]
pub struct Overlay {
    /// Filled dots (1 px radius): position (px) and colour.
    pub dots: Vec<(Point2<f64>, [u8; 3])>,
    /// Open polylines (2 px wide): points (px) and colour.
    pub lines: Vec<(Vec<Point2<f64>>, [u8; 3])>,
    /// Text lines: text, bottom-left origin (px, rounded down) and colour; drawn with a black
    /// outline.
    pub texts: Vec<(String, Point2<f64>, [u8; 3])>,
}

/// `text` in the ASCII the Hershey fonts draw: °, ±, ×, σ, dashes spelled out, anything else
/// non-ASCII as '?'.
pub fn hershey_text(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for ch in text.chars() {
        match ch {
            '°' => out.push_str(" deg"),
            '±' => out.push_str("+/-"),
            '×' => out.push('x'),
            'σ' => out.push_str("sigma"),
            '–' | '—' | '−' => out.push('-'),
            'μ' | 'µ' => out.push_str("mu"),
            c if c.is_ascii() => out.push(c),
            _ => out.push('?'),
        }
    }
    out
}

/// Draws `overlay` over a copy of `frame` (anti-aliased, OpenCV's Hershey font) and encodes
/// it as PNG.
pub fn overlay_png(frame: &Frame, overlay: &Overlay) -> Result<Vec<u8>, CvError> {
    use opencv::core::{Point, Scalar};
    use opencv::imgproc::{circle, polylines, put_text, FONT_HERSHEY_SIMPLEX, LINE_AA};
    let mut m = frame.mat.try_clone().map_err(CvError::wrap("Mat::clone"))?;
    let col = |c: [u8; 3]| Scalar::new(c[2] as f64, c[1] as f64, c[0] as f64, 0.0);
    // Sub-pixel drawing with 4 fractional bits.
    let fix =
        |p: &Point2<f64>| Point::new((p.x * 16.0).round() as i32, (p.y * 16.0).round() as i32);
    for (pts, c) in &overlay.lines {
        let v: Vector<Point> = pts.iter().map(fix).collect();
        polylines(&mut m, &v, false, col(*c), 2, LINE_AA, 4).map_err(CvError::wrap("polylines"))?;
    }
    for (p, c) in &overlay.dots {
        circle(&mut m, fix(p), 16, col(*c), -1, LINE_AA, 4).map_err(CvError::wrap("circle"))?;
    }
    for (t, p, c) in &overlay.texts {
        let org = Point::new(p.x as i32, p.y as i32);
        let t = &hershey_text(t);
        put_text(
            &mut m,
            t,
            org,
            FONT_HERSHEY_SIMPLEX,
            0.9,
            Scalar::all(0.0),
            5,
            LINE_AA,
            false,
        )
        .map_err(CvError::wrap("putText"))?;
        put_text(
            &mut m,
            t,
            org,
            FONT_HERSHEY_SIMPLEX,
            0.9,
            col(*c),
            2,
            LINE_AA,
            false,
        )
        .map_err(CvError::wrap("putText"))?;
    }
    let mut buf = Vector::<u8>::new();
    opencv::imgcodecs::imencode(".png", &m, &mut buf, &Vector::new())
        .map_err(CvError::wrap("imencode png"))?;
    Ok(buf.to_vec())
}
