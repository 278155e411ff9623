//! Camera calibration files in OpenCV's FileStorage YAML, through OpenCV's own reader/writer.
//!
//! Stopgap until the calibration module's own YAML reader lands (issue 3); it accepts the key
//! spellings of OpenCV's samples (`camera_matrix` / `Camera_Matrix`, `distortion_coefficients`
//! / `Distortion_Coefficients`, `image_width` / `image_height`).

use super::CvError;
use crate::camera::{CameraModel, Distortion};
use opencv::core::{FileStorage, FileStorage_Mode, Mat, CV_64F};
use opencv::prelude::*;
use std::path::Path;

fn first_node(fs: &FileStorage, names: &[&str]) -> Result<Option<opencv::core::FileNode>, CvError> {
    for n in names {
        let node = fs.get(n).map_err(CvError::wrap("FileStorage::get"))?;
        if !node.is_none().map_err(CvError::wrap("FileNode::is_none"))? {
            return Ok(Some(node));
        }
    }
    Ok(None)
}

fn mat_values(m: &Mat, op: &'static str) -> Result<Vec<f64>, CvError> {
    let mut d = Mat::default();
    m.convert_to(&mut d, CV_64F, 1.0, 0.0).map_err(CvError::wrap(op))?;
    let d = if d.is_continuous() { d } else { d.try_clone().map_err(CvError::wrap(op))? };
    Ok(d.data_typed::<f64>().map_err(CvError::wrap(op))?.to_vec())
}

/// Reads a camera from an OpenCV FileStorage YAML file.
pub fn read_calibration_yaml(path: &Path) -> Result<CameraModel, CvError> {
    let bad = |detail: String| CvError::Unexpected { operation: "read_calibration_yaml", detail };
    if !path.is_file() {
        return Err(bad(format!("{} does not exist", path.display())));
    }
    let fs = FileStorage::new(path, FileStorage_Mode::READ as i32, "").map_err(CvError::wrap("FileStorage::open"))?;
    if !fs.is_opened().map_err(CvError::wrap("FileStorage::is_opened"))? {
        return Err(bad(format!("{} is not a FileStorage file", path.display())));
    }
    let k = first_node(&fs, &["camera_matrix", "Camera_Matrix", "cameraMatrix", "K"])?
        .ok_or_else(|| bad("no camera_matrix".into()))?;
    let k = mat_values(&k.mat().map_err(CvError::wrap("FileNode::mat"))?, "camera_matrix")?;
    if k.len() != 9 {
        return Err(bad(format!("camera_matrix has {} values, expected 9", k.len())));
    }
    let d = match first_node(&fs, &["distortion_coefficients", "Distortion_Coefficients", "dist_coeffs", "distCoeffs", "D"])? {
        Some(n) => mat_values(&n.mat().map_err(CvError::wrap("FileNode::mat"))?, "distortion_coefficients")?,
        None => vec![0.0; 5],
    };
    let distortion = Distortion::from_opencv(&d).ok_or_else(|| bad(format!("distortion_coefficients has {} values, expected 4, 5 or 8", d.len())))?;
    let int = |names: &[&str]| -> Result<u32, CvError> {
        match first_node(&fs, names)? {
            Some(n) => {
                let v = n.to_f64().map_err(CvError::wrap("FileNode::real"))?;
                if v >= 1.0 && v < 100_000.0 {
                    Ok(v as u32)
                } else {
                    Err(bad(format!("{} = {v} is not an image size", names[0])))
                }
            }
            None => Err(bad(format!("no {}", names[0]))),
        }
    };
    let width_px = int(&["image_width", "Image_Width", "width"])?;
    let height_px = int(&["image_height", "Image_Height", "height"])?;
    Ok(CameraModel {
        fx_px: k[0],
        fy_px: k[4],
        cx_px: k[2],
        cy_px: k[5],
        skew_px: k[1],
        distortion,
        width_px,
        height_px,
    })
}

/// Writes a camera as OpenCV FileStorage YAML text.
pub fn calibration_yaml(camera: &CameraModel) -> Result<String, CvError> {
    let mut fs = FileStorage::new(
        "calibration.yml",
        FileStorage_Mode::WRITE as i32 | FileStorage_Mode::MEMORY as i32,
        "",
    )
    .map_err(CvError::wrap("FileStorage::open (memory)"))?;
    let c = camera;
    let k = Mat::from_slice_2d(&[[c.fx_px, c.skew_px, c.cx_px], [0.0, c.fy_px, c.cy_px], [0.0, 0.0, 1.0]])
        .map_err(CvError::wrap("Mat::from_slice_2d"))?;
    let dv = c.distortion.to_opencv();
    let d = Mat::from_slice(&dv).map_err(CvError::wrap("Mat::from_slice"))?;
    let d = d.reshape(1, dv.len() as i32).map_err(CvError::wrap("Mat::reshape"))?.try_clone().map_err(CvError::wrap("clone"))?;
    opencv::core::write_i32(&mut fs, "image_width", c.width_px as i32).map_err(CvError::wrap("write"))?;
    opencv::core::write_i32(&mut fs, "image_height", c.height_px as i32).map_err(CvError::wrap("write"))?;
    opencv::core::write_mat(&mut fs, "camera_matrix", &k).map_err(CvError::wrap("write"))?;
    opencv::core::write_mat(&mut fs, "distortion_coefficients", &d).map_err(CvError::wrap("write"))?;
    fs.release_and_get_string().map_err(CvError::wrap("FileStorage::release"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaml_round_trip_through_opencv() {
        let cam = CameraModel {
            fx_px: 2000.5,
            fy_px: 2001.25,
            cx_px: 959.5,
            cy_px: 539.5,
            skew_px: 0.0,
            distortion: Distortion { k1: -0.1, k2: 0.02, p1: 0.001, p2: -0.002, k3: 0.0, ..Default::default() },
            width_px: 1920,
            height_px: 1080,
        };
        let text = calibration_yaml(&cam).unwrap();
        assert!(text.starts_with("%YAML:1.0"), "{text}");
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.yml");
        std::fs::write(&p, &text).unwrap();
        assert_eq!(read_calibration_yaml(&p).unwrap(), cam);
        assert!(read_calibration_yaml(&dir.path().join("none.yml")).unwrap_err().to_string().contains("does not exist"));
    }
}
