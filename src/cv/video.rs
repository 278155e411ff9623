//! videoio calls: frames from a camera or a video file, and MJPG/AVI writing (for tests and
//! for users who want to record a bench run).
//!
//! Cameras are opened through V4L2 on Linux (`/dev/videoN` or an index); files through any
//! backend OpenCV has (Debian's build: FFmpeg, GStreamer, and OpenCV's own MJPEG reader).
//! Frames come out as [`Frame`] (8-bit BGR, the measurement's input).

use super::imgproc::Frame;
use super::CvError;
use image::RgbImage;
use opencv::core::{Mat, Size};
use opencv::prelude::*;
use opencv::videoio;

/// An open camera or video file.
pub struct VideoSource {
    cap: videoio::VideoCapture,
    /// What was opened (for messages).
    pub name: String,
}

impl VideoSource {
    /// Opens camera `index` (V4L2). `None` when no such camera answers.
    pub fn camera(index: i32) -> Result<Option<VideoSource>, CvError> {
        let cap = videoio::VideoCapture::new(index, videoio::CAP_V4L2)
            .map_err(CvError::wrap("VideoCapture(index)"))?;
        Self::opened(cap, format!("camera {index}"))
    }

    /// Opens a video file. `None` when no backend can read it.
    pub fn file(path: &str) -> Result<Option<VideoSource>, CvError> {
        let cap = videoio::VideoCapture::from_file(path, videoio::CAP_ANY)
            .map_err(CvError::wrap("VideoCapture(file)"))?;
        Self::opened(cap, path.to_string())
    }

    fn opened(cap: videoio::VideoCapture, name: String) -> Result<Option<VideoSource>, CvError> {
        let ok = cap
            .is_opened()
            .map_err(CvError::wrap("VideoCapture::isOpened"))?;
        Ok(ok.then_some(VideoSource { cap, name }))
    }

    /// The next frame, or `None` at the end of a file (or when a camera stops delivering).
    pub fn read(&mut self) -> Result<Option<Frame>, CvError> {
        let mut m = Mat::default();
        let ok = self
            .cap
            .read(&mut m)
            .map_err(CvError::wrap("VideoCapture::read"))?;
        if !ok || m.empty() {
            return Ok(None);
        }
        Frame::from_bgr_mat(m).map(Some)
    }

    /// Grabs a frame without decoding it (to skip frames quickly); false at the end.
    pub fn skip(&mut self) -> Result<bool, CvError> {
        self.cap.grab().map_err(CvError::wrap("VideoCapture::grab"))
    }

    fn get(&self, prop: i32) -> f64 {
        self.cap.get(prop).unwrap_or(0.0)
    }

    /// Frames per second the file or camera reports (0 when unknown).
    pub fn fps(&self) -> f64 {
        self.get(videoio::CAP_PROP_FPS)
    }

    /// Frame count of a file (0 when unknown, e.g. a camera).
    pub fn frame_count(&self) -> u64 {
        let n = self.get(videoio::CAP_PROP_FRAME_COUNT);
        if n.is_finite() && n > 0.0 {
            n as u64
        } else {
            0
        }
    }

    /// Frame size (width, height) in pixels as reported (0 when unknown).
    pub fn size(&self) -> (u32, u32) {
        (
            self.get(videoio::CAP_PROP_FRAME_WIDTH).max(0.0) as u32,
            self.get(videoio::CAP_PROP_FRAME_HEIGHT).max(0.0) as u32,
        )
    }
}

/// Writes `frames` as Motion-JPEG in an AVI container at `fps` (OpenCV's built-in MJPEG
/// encoder, no codec library needed). Every frame must have the first frame's size.
pub fn write_mjpg_avi<'a>(
    path: &str,
    fps: f64,
    frames: impl IntoIterator<Item = &'a RgbImage>,
) -> Result<usize, CvError> {
    let mut it = frames.into_iter().peekable();
    let Some(first) = it.peek() else {
        return Err(CvError::Unexpected {
            operation: "VideoWriter",
            detail: "no frames".into(),
        });
    };
    let size = Size::new(first.width() as i32, first.height() as i32);
    let fourcc = videoio::VideoWriter::fourcc('M', 'J', 'P', 'G')
        .map_err(CvError::wrap("VideoWriter::fourcc"))?;
    let mut w = videoio::VideoWriter::new_with_backend(
        path,
        videoio::CAP_OPENCV_MJPEG,
        fourcc,
        fps,
        size,
        true,
    )
    .map_err(CvError::wrap("VideoWriter"))?;
    if !w
        .is_opened()
        .map_err(CvError::wrap("VideoWriter::isOpened"))?
    {
        return Err(CvError::Unexpected {
            operation: "VideoWriter",
            detail: format!("cannot open {path} for MJPG/AVI"),
        });
    }
    let mut n = 0;
    for img in it {
        if img.width() as i32 != size.width || img.height() as i32 != size.height {
            return Err(CvError::Unexpected {
                operation: "VideoWriter::write",
                detail: format!(
                    "frame {n} is {}×{}, the video {}×{}",
                    img.width(),
                    img.height(),
                    size.width,
                    size.height
                ),
            });
        }
        let m = super::mat_from_rgb(img)?;
        w.write(&m).map_err(CvError::wrap("VideoWriter::write"))?;
        n += 1;
    }
    w.release().map_err(CvError::wrap("VideoWriter::release"))?;
    Ok(n)
}
