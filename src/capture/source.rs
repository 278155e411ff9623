//! Where frames come from: a camera (`/dev/video0` or an index, through OpenCV's V4L2
//! backend), a video file (any backend of Debian's OpenCV), or an image sequence
//! (`frames/%04d.png`, read here file by file so each frame's own bytes can be kept).

use super::CaptureError;
use crate::cv::imgproc::{decode, Frame};
use crate::cv::video::VideoSource;
use std::path::{Path, PathBuf};

/// Frames a camera delivers before the one kept on a grab: V4L2 queues a few buffers, so the
/// first reads after a pause are stale pictures of the moment before the key was pressed.
pub const CAMERA_FLUSH_FRAMES: usize = 4;

/// A source as given on the command line.
#[derive(Debug, Clone, PartialEq)]
pub enum SourceSpec {
    /// A camera by V4L2 index (`/dev/videoN` or `N`).
    Camera(i32),
    /// A video file.
    Video(PathBuf),
    /// A printf pattern with one integer conversion (`%d`, `%04d`).
    Sequence(String),
}

impl SourceSpec {
    /// `/dev/videoN` or an integer: a camera; a pattern with `%…d`: an image sequence;
    /// anything else: a video file.
    pub fn parse(s: &str) -> Result<SourceSpec, CaptureError> {
        let bad = |m: &str| CaptureError::Parameter {
            name: "--source",
            value: s.to_string(),
            expected: m.to_string(),
        };
        if let Some(n) = s.strip_prefix("/dev/video") {
            return n
                .parse::<i32>()
                .map(SourceSpec::Camera)
                .map_err(|_| bad("a camera device /dev/videoN"));
        }
        if let Ok(n) = s.parse::<i32>() {
            return if (0..=255).contains(&n) {
                Ok(SourceSpec::Camera(n))
            } else {
                Err(bad("a camera index 0…255"))
            };
        }
        if s.contains('%') {
            printf_index(s, 0).ok_or_else(|| {
                bad("an image-sequence pattern with one integer conversion, e.g. frames/%04d.png")
            })?;
            return Ok(SourceSpec::Sequence(s.to_string()));
        }
        Ok(SourceSpec::Video(PathBuf::from(s)))
    }
}

/// `pattern` with its one `%d` / `%0Nd` conversion replaced by `i`; `None` for other patterns.
pub fn printf_index(pattern: &str, i: u64) -> Option<String> {
    let start = pattern.find('%')?;
    let rest = &pattern[start + 1..];
    let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    let after = &rest[digits.len()..];
    let tail = after.strip_prefix('d')?;
    if tail.contains('%') {
        return None;
    }
    let width: usize = if digits.is_empty() {
        0
    } else {
        digits.parse().ok().filter(|w| *w <= 12)?
    };
    Some(format!("{}{:0width$}{}", &pattern[..start], i, tail))
}

/// One frame from a source.
pub struct SourceFrame {
    /// The decoded frame.
    pub frame: Frame,
    /// Frame number in the source (0-based).
    pub index: u64,
    /// Time in the source (s): index / fps for files, seconds since opening for a camera.
    pub time_s: f64,
    /// The file's own bytes and extension (image sequences), kept untouched in the dataset.
    pub original: Option<(Vec<u8>, String)>,
    /// Where the frame came from, for messages: the image file of a sequence, the video and
    /// the frame's number and time, or the camera.
    pub name: String,
}

enum Inner {
    Camera(VideoSource, std::time::Instant),
    Video(VideoSource),
    Sequence {
        pattern: String,
        next: u64,
        path: Option<PathBuf>,
    },
}

/// An open source.
pub struct Source {
    inner: Inner,
    fps: f64,
    index: u64,
    /// What was opened (for messages).
    pub name: String,
}

impl Source {
    /// Opens `spec`; `fps` overrides the frame rate (needed for a sequence's `time_s`).
    pub fn open(spec: &SourceSpec, fps: Option<f64>) -> Result<Source, CaptureError> {
        let cv = |e: crate::cv::CvError| CaptureError::Source(e.to_string());
        match spec {
            SourceSpec::Camera(i) => {
                let cam = VideoSource::camera(*i).map_err(cv)?.ok_or_else(|| {
                    CaptureError::Source(format!(
                        "/dev/video{i}: no camera answers (is it connected, and readable by this user?)"
                    ))
                })?;
                let f = fps.unwrap_or_else(|| cam.fps());
                Ok(Source {
                    name: cam.name.clone(),
                    inner: Inner::Camera(cam, std::time::Instant::now()),
                    fps: f,
                    index: 0,
                })
            }
            SourceSpec::Video(p) => {
                if !p.is_file() {
                    return Err(CaptureError::Source(format!(
                        "{}: no such video file",
                        p.display()
                    )));
                }
                let v = VideoSource::file(&p.to_string_lossy())
                    .map_err(cv)?
                    .ok_or_else(|| {
                        CaptureError::Source(format!(
                            "{}: not a video OpenCV can read (no backend opened it)",
                            p.display()
                        ))
                    })?;
                let f = fps.unwrap_or_else(|| v.fps());
                if !(f.is_finite() && f > 0.0) {
                    return Err(CaptureError::Source(format!(
                        "{}: the file reports no frame rate; give --fps",
                        p.display()
                    )));
                }
                Ok(Source {
                    name: p.display().to_string(),
                    inner: Inner::Video(v),
                    fps: f,
                    index: 0,
                })
            }
            SourceSpec::Sequence(pattern) => {
                // The first file: index 0 or 1 (both conventions are common).
                let first = (0..=1)
                    .find(|&i| printf_index(pattern, i).is_some_and(|p| Path::new(&p).is_file()))
                    .ok_or_else(|| {
                        CaptureError::Source(format!(
                            "{pattern}: no image for index 0 or 1 ({} missing)",
                            printf_index(pattern, 0).unwrap_or_default()
                        ))
                    })?;
                Ok(Source {
                    name: pattern.clone(),
                    inner: Inner::Sequence {
                        pattern: pattern.clone(),
                        next: first,
                        path: None,
                    },
                    fps: fps.unwrap_or(1.0),
                    index: 0,
                })
            }
        }
    }

    /// Frames per second used for times.
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// True for a live camera.
    pub fn is_camera(&self) -> bool {
        matches!(self.inner, Inner::Camera(..))
    }

    /// Frames in the source when known (a video file's count).
    pub fn frame_count(&self) -> Option<u64> {
        match &self.inner {
            Inner::Video(v) => Some(v.frame_count()).filter(|&n| n > 0),
            _ => None,
        }
    }

    /// The next frame (a camera: the current picture after flushing its queue); `None` at the
    /// end of a file or sequence.
    pub fn next_frame(&mut self) -> Result<Option<SourceFrame>, CaptureError> {
        let cv = |e: crate::cv::CvError| CaptureError::Source(e.to_string());
        let index = self.index;
        let out = match &mut self.inner {
            Inner::Camera(cam, t0) => {
                let mut last = None;
                for _ in 0..=CAMERA_FLUSH_FRAMES {
                    match cam.read().map_err(cv)? {
                        Some(f) => last = Some(f),
                        None => break,
                    }
                }
                last.map(|frame| SourceFrame {
                    frame,
                    index,
                    time_s: t0.elapsed().as_secs_f64(),
                    original: None,
                    name: self.name.clone(),
                })
            }
            Inner::Video(v) => v.read().map_err(cv)?.map(|frame| SourceFrame {
                frame,
                index,
                time_s: index as f64 / self.fps,
                original: None,
                name: format!(
                    "{} frame {index} (t = {:.3} s)",
                    self.name,
                    index as f64 / self.fps
                ),
            }),
            Inner::Sequence {
                pattern,
                next,
                path,
            } => {
                let Some(p) = printf_index(pattern, *next) else {
                    return Ok(None);
                };
                let p = PathBuf::from(p);
                if !p.is_file() {
                    return Ok(None);
                }
                let bytes = std::fs::read(&p).map_err(|e| {
                    CaptureError::Source(format!("{}: cannot read: {e}", p.display()))
                })?;
                let frame = decode(&bytes)
                    .map_err(|e| CaptureError::Source(format!("{}: {e}", p.display())))?;
                let ext = p
                    .extension()
                    .map(|e| e.to_string_lossy().to_lowercase())
                    .unwrap_or_else(|| "png".into());
                *next += 1;
                let name = p.display().to_string();
                *path = Some(p);
                Some(SourceFrame {
                    frame,
                    index,
                    time_s: index as f64 / self.fps,
                    original: Some((bytes, ext)),
                    name,
                })
            }
        };
        if out.is_some() {
            self.index += 1;
        }
        Ok(out)
    }

    /// Skips frames up to (not including) `index`, without decoding where the source allows.
    pub fn skip_to(&mut self, index: u64) -> Result<(), CaptureError> {
        while self.index < index {
            let more = match &mut self.inner {
                Inner::Video(v) => v.skip().map_err(|e| CaptureError::Source(e.to_string()))?,
                Inner::Sequence { next, pattern, .. } => {
                    let exists =
                        printf_index(pattern, *next).is_some_and(|p| Path::new(&p).is_file());
                    *next += 1;
                    exists
                }
                Inner::Camera(..) => return Ok(()),
            };
            if !more {
                return Ok(());
            }
            self.index += 1;
        }
        Ok(())
    }

    /// The index of the next frame.
    pub fn position(&self) -> u64 {
        self.index
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_parse_by_form() {
        assert_eq!(
            SourceSpec::parse("/dev/video2").unwrap(),
            SourceSpec::Camera(2)
        );
        assert_eq!(SourceSpec::parse("0").unwrap(), SourceSpec::Camera(0));
        assert_eq!(
            SourceSpec::parse("f/%04d.png").unwrap(),
            SourceSpec::Sequence("f/%04d.png".into())
        );
        assert!(SourceSpec::parse("f/%s.png").is_err());
        assert!(SourceSpec::parse("/dev/videox").is_err());
        assert_eq!(
            SourceSpec::parse("run.avi").unwrap(),
            SourceSpec::Video("run.avi".into())
        );
        assert_eq!(printf_index("a/%04d.png", 7).unwrap(), "a/0007.png");
        assert_eq!(printf_index("a/%d.png", 12).unwrap(), "a/12.png");
        assert!(printf_index("a/%d_%d.png", 1).is_none());
    }
}
