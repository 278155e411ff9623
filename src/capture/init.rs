//! `tendon-bench init DIR`: a session skeleton a researcher edits rather than writes —
//! `session.toml`, one dataset folder with a commented `rig.toml` (every key, its unit, its
//! default, the colour names) and an empty `manifest.csv`, a `calibration/` folder for the
//! checkerboard photos, and `README.txt` with the next steps. Nothing that exists is
//! overwritten: an existing `session.toml` is kept, an existing dataset folder is refused.

use super::recorder::DATASET_OWNER;
use super::{count, CaptureError};
use crate::dataset::{parse_rig, MANIFEST_HEADER, NAMED_COLOURS};
use crate::output::{OutDir, Policy};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What the skeleton describes.
#[derive(Debug, Clone)]
pub struct InitOptions {
    /// The dataset folder's name inside the session.
    pub dataset: String,
    /// One length per joint (mm), base first.
    pub lengths_mm: Vec<f64>,
    /// One colour name per joint.
    pub colours: Vec<String>,
    /// Background pattern: inner corners (columns, rows) and square size (mm).
    pub pattern_corners: [u32; 2],
    /// Background pattern square size (mm).
    pub pattern_square_mm: f64,
    /// Height of the marker plane above the pattern plane (mm; the module's radius), 0…100.
    pub marker_height_mm: f64,
    /// A calibration file copied into the dataset as `camera.yml` (or `.xml`, `.json`, with
    /// `.gz`: see [`camera_file_name`]).
    pub calibration: Option<PathBuf>,
    /// The calibration board of `calibration/` (inner corners "CxR", square mm), written into
    /// session.toml's `[calibration]` when given.
    pub board: Option<(String, f64)>,
}

impl Default for InitOptions {
    fn default() -> Self {
        InitOptions {
            dataset: "module-1".into(),
            lengths_mm: vec![6.0],
            colours: vec!["red".into()],
            pattern_corners: [19, 11],
            pattern_square_mm: 2.0,
            marker_height_mm: 2.0,
            calibration: None,
            board: None,
        }
    }
}

/// The files written, relative to the session folder.
#[derive(Debug, Clone)]
pub struct InitOutcome {
    /// Files written (paths relative to the session folder).
    pub written: Vec<String>,
    /// Files that existed and were kept unchanged (relative to the session folder).
    pub kept: Vec<String>,
}

impl InitOutcome {
    /// The lines `init` prints for the session folder `dir`: each file written, each kept,
    /// and where the next steps are.
    pub fn lines(&self, dir: &std::path::Path) -> Vec<String> {
        let wrote = self
            .written
            .iter()
            .map(|f| format!("wrote {}", dir.join(f).display()));
        let kept = self.kept.iter().map(|f| {
            format!(
                "kept  {} (exists; never overwritten)",
                dir.join(f).display()
            )
        });
        let next = format!("next steps: {}", dir.join("README.txt").display());
        wrote.chain(kept).chain(std::iter::once(next)).collect()
    }
}

fn bad(name: &'static str, value: impl ToString, expected: &str) -> CaptureError {
    CaptureError::Parameter {
        name,
        value: value.to_string(),
        expected: expected.into(),
    }
}

impl InitOptions {
    /// Checks every value (names, counts, ranges) before anything is written.
    pub fn validate(&self) -> Result<(), CaptureError> {
        if !crate::session::spec::is_plain_name(&self.dataset) {
            return Err(bad("--dataset", &self.dataset, "one plain folder name"));
        }
        let n = self.lengths_mm.len();
        if !(1..=crate::dataset::MAX_JOINTS).contains(&n) {
            return Err(bad("--joints", n, "1 to 3 joints"));
        }
        for l in &self.lengths_mm {
            if !(l.is_finite() && *l > 0.0 && *l <= 100.0) {
                return Err(bad("--length-mm", l, "joint lengths in (0, 100] mm"));
            }
        }
        if self.colours.len() != n {
            return Err(bad(
                "--colours",
                self.colours.join(","),
                &format!(
                    "{} for {} (one colour per joint length)",
                    count(self.colours.len() as u64, "colour"),
                    count(n as u64, "joint")
                ),
            ));
        }
        for (i, c) in self.colours.iter().enumerate() {
            if !NAMED_COLOURS.iter().any(|(k, _)| k == c) {
                let names: Vec<&str> = NAMED_COLOURS.iter().map(|(k, _)| *k).collect();
                return Err(bad("--colours", c, &format!("one of {}", names.join(", "))));
            }
            if self.colours[..i].contains(c) {
                return Err(bad(
                    "--colours",
                    c,
                    "distinct colours (joints are told apart by colour)",
                ));
            }
        }
        let [c, r] = self.pattern_corners;
        if !(2..=1000).contains(&c) || !(2..=1000).contains(&r) {
            return Err(bad(
                "--pattern",
                format!("{c}x{r}"),
                "inner corners CxR, each 2…1000",
            ));
        }
        if !(self.pattern_square_mm.is_finite()
            && self.pattern_square_mm > 0.0
            && self.pattern_square_mm <= 100.0)
        {
            return Err(bad(
                "--pattern-square-mm",
                self.pattern_square_mm,
                "(0, 100] mm",
            ));
        }
        if !(self.marker_height_mm.is_finite() && (0.0..=100.0).contains(&self.marker_height_mm)) {
            return Err(bad(
                "--marker-height-mm",
                self.marker_height_mm,
                "[0, 100] mm",
            ));
        }
        if let Some((b, sq)) = &self.board {
            crate::camera::BoardGeometry::parse(b, *sq).map_err(|e| {
                bad(
                    "--board / --board-square-mm",
                    format!("{b} / {sq}"),
                    &e.to_string(),
                )
            })?;
        }
        Ok(())
    }
}

/// The colours of the joints when `--colours` is not given, base first.
pub const DEFAULT_COLOURS: [&str; 3] = ["red", "green", "blue"];

/// The name the calibration copied by `init` gets in the dataset, by its content's format:
/// `camera.yml` (OpenCV or ROS YAML), `camera.xml` or `camera.json`, with `.gz` when the file is
/// gzip-compressed. OpenCV and other tools choose the parser by the extension, so the copy is
/// named for what it holds, whatever the source file was called.
pub fn camera_file_name(bytes: &[u8]) -> String {
    use std::io::Read as _;
    let gz = bytes.starts_with(&[0x1f, 0x8b]);
    let mut head = Vec::new();
    if gz {
        // The first bytes tell the format; a broken stream leaves what it gave.
        let _ = flate2::read::MultiGzDecoder::new(bytes)
            .take(4096)
            .read_to_end(&mut head);
    } else {
        head.extend_from_slice(&bytes[..bytes.len().min(4096)]);
    }
    let text = String::from_utf8_lossy(&head);
    let t = text.trim_start_matches('\u{feff}').trim_start();
    let ext = if t.starts_with('<') {
        "xml"
    } else if t.starts_with('{') {
        "json"
    } else {
        "yml"
    };
    format!("camera.{ext}{}", if gz { ".gz" } else { "" })
}

/// The commented rig.toml of `o`, naming `camera_file` (in the dataset folder) as the
/// calibration.
pub fn rig_toml(o: &InitOptions, camera_file: &str) -> String {
    let names: Vec<&str> = NAMED_COLOURS.iter().map(|(k, _)| *k).collect();
    let mut t = String::new();
    let _ = writeln!(t, "# rig.toml — how this bench dataset was set up. Units are in the key names (_mm: millimetres).");
    let _ = writeln!(t, "# Unknown keys are errors; every problem is reported with its line (`tendon-bench dataset check`).\n");
    let _ = writeln!(
        t,
        "[pattern]                       # the background checkerboard in the module's plane"
    );
    let _ = writeln!(t, "inner_corners = [{}, {}]          # inner corners: columns, rows (any visible part is used)", o.pattern_corners[0], o.pattern_corners[1]);
    let _ = writeln!(
        t,
        "square_mm = {}                 # side of one square (mm)",
        o.pattern_square_mm
    );
    let _ = writeln!(t, "marker_height_mm = {}          # marker plane above the pattern plane: the module's radius (mm); default 0\n", o.marker_height_mm);
    let _ = writeln!(t, "[camera]");
    let _ = writeln!(t, "calibration = \"{camera_file}\"      # OpenCV FileStorage or ROS camera_info file, relative to this file\n");
    for (i, (l, c)) in o.lengths_mm.iter().zip(&o.colours).enumerate() {
        let _ = writeln!(
            t,
            "[[joint]]                       # joint {} ({})",
            i + 1,
            if i == 0 {
                "base"
            } else if i + 1 == o.lengths_mm.len() {
                "tip"
            } else {
                "middle"
            }
        );
        let _ = writeln!(
            t,
            "length_mm = {l}                 # joint length L = l1 + l2 (mm)"
        );
        let _ = writeln!(
            t,
            "# marker_length_mm = {l}        # painted marker length L_cur (mm), centred on the joint; default length_mm"
        );
        let _ = writeln!(t, "colour = \"{c}\"                 # {} — or {{ hue_deg = [from, to], min_saturation = 0.35, min_value = 0.2 }}\n", names.join(", "));
    }
    let _ = writeln!(t, "[module]                        # geometry for the models; defaults are the dissertation's Table 2.2");
    let _ = writeln!(
        t,
        "vertebra_length_mm = 5.0        # rigid vertebra between joints (mm)"
    );
    let _ = writeln!(
        t,
        "vertebra_diameter_mm = 3.0      # vertebra (tube inner) diameter d (mm)"
    );
    let _ = writeln!(
        t,
        "tube_outer_diameter_mm = 4.0    # elastic tube outer diameter D (mm)"
    );
    let _ = writeln!(
        t,
        "tendon_offset_mm = 1.0          # tendon distance from the neutral axis r_T (mm)"
    );
    t
}

fn session_toml(o: &InitOptions) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# session.toml — a bench session: calibration photos and one folder per dataset."
    );
    let _ = writeln!(t, "title = \"New bench session\"\n");
    match &o.board {
        Some((b, sq)) => {
            let _ = writeln!(
                t,
                "[calibration]                # checkerboard photos in calibration/"
            );
            let _ = writeln!(t, "folder = \"calibration\"");
            let _ = writeln!(
                t,
                "board = \"{b}\"                # inner corners, columns x rows"
            );
            let _ = writeln!(t, "square_mm = {sq}\n");
        }
        None => {
            let _ = writeln!(t, "# [calibration]              # uncomment once calibration/ holds checkerboard photos;");
            let _ = writeln!(t, "# folder = \"calibration\"     # until then each dataset uses its rig.toml's camera file");
            let _ = writeln!(
                t,
                "# board = \"9x6\"              # inner corners, columns x rows"
            );
            let _ = writeln!(t, "# square_mm = 25.0\n");
        }
    }
    let _ = writeln!(t, "[measure]");
    let _ = writeln!(t, "method = \"geometric\"          # geometric, hyper, taubin, or kasa (the dissertation's Eqs 4.1–4.4)");
    let _ = writeln!(
        t,
        "overlays = 3                  # overlay pictures kept per dataset"
    );
    let _ = writeln!(
        t,
        "vertebrae = true              # also read each joint from its vertebrae's outlines; false if they are not plain cylinders\n"
    );
    let _ = writeln!(
        t,
        "# datasets = [\"{}\"]          # default: every sub-folder but calibration/",
        o.dataset
    );
    t
}

fn readme(o: &InitOptions, dir: &Path, camera_file: &str) -> String {
    let d = dir.display();
    let ds = &o.dataset;
    format!(
        "Next steps for this bench session\n\
         =================================\n\n\
         1. Calibrate the camera: photograph a checkerboard in 10–20 poses (tilted, near the corners),\n   \
            put the photos in {d}/calibration/, then\n     \
            tendon-bench calibrate {d}/calibration --board 9x6 --square-mm 25 --out {d}/{ds}/{camera_file}\n   \
            (and uncomment [calibration] in session.toml to recalibrate on every run).\n\
         2. Check {d}/{ds}/rig.toml: pattern, joint lengths and colours, module geometry.\n\
         3. Capture: hang each load and grab a frame, with the angles shown at once:\n     \
            tendon-bench capture {d}/{ds} --source /dev/video0\n   \
            (or --source video.avi --plan plan.csv, or --tension-log loadcell.csv).\n\
         4. tendon-bench dataset check {d}/{ds} --decode\n\
         5. tendon-bench run --session {d} --out {d}-out   → {d}-out/report.html\n"
    )
}

/// Writes the skeleton into `dir` (created when absent).
pub fn init(dir: &Path, o: &InitOptions) -> Result<InitOutcome, CaptureError> {
    o.validate()?;
    let inputs: Vec<&Path> = o.calibration.iter().map(|p| p.as_path()).collect();
    let calibration = match &o.calibration {
        Some(p) => {
            let bytes = std::fs::read(p).map_err(|e| CaptureError::Parameter {
                name: "--calibration",
                value: p.display().to_string(),
                expected: format!("a readable calibration file ({e})"),
            })?;
            crate::camera::read_calibration(p).map_err(|e| CaptureError::Parameter {
                name: "--calibration",
                value: p.display().to_string(),
                expected: format!("a calibration file tendon-bench reads: {e}"),
            })?;
            Some(bytes)
        }
        None => None,
    };
    let out = OutDir::open(dir, &inputs, DATASET_OWNER, Policy::Add, false)
        .map_err(|e| CaptureError::Dataset(e.to_string()))?;
    if out.exists(&o.dataset) {
        return Err(CaptureError::Dataset(format!(
            "{}: exists: init never overwrites a dataset (choose another --dataset)",
            dir.join(&o.dataset).display()
        )));
    }
    let camera_file = calibration
        .as_deref()
        .map_or_else(|| "camera.yml".to_string(), camera_file_name);
    // Check the rig before writing anything.
    let rig = rig_toml(o, &camera_file);
    let rig_path = dir.join(&o.dataset).join("rig.toml");
    let (_, problems) = parse_rig(&rig_path, &rig);
    if let Some(p) = problems.iter().find(|p| !p.message.contains("calibration")) {
        return Err(CaptureError::Dataset(format!(
            "generated rig.toml is invalid: {p}"
        )));
    }
    let mut written = Vec::new();
    let mut kept = Vec::new();
    // The dataset's files are journaled in the dataset folder itself, so that `capture` (which
    // opens the dataset folder) knows rig.toml and manifest.csv as the tool's own.
    let mut dataset_files: Vec<(String, Vec<u8>)> = vec![
        ("rig.toml".into(), rig.into_bytes()),
        (
            "manifest.csv".into(),
            format!("{MANIFEST_HEADER}\n").into_bytes(),
        ),
    ];
    if let Some(b) = calibration {
        dataset_files.push((camera_file.clone(), b));
    }
    let session_files: Vec<(String, Vec<u8>)> = vec![
        (
            "calibration/README.txt".into(),
            b"Checkerboard photos for the camera calibration go here (see ../README.txt).\n"
                .to_vec(),
        ),
        (
            "README.txt".into(),
            readme(o, dir, &camera_file).into_bytes(),
        ),
        ("session.toml".into(), session_toml(o).into_bytes()),
    ];
    let ds_out = OutDir::open(
        &dir.join(&o.dataset),
        &inputs,
        DATASET_OWNER,
        Policy::Add,
        false,
    )
    .map_err(|e| CaptureError::Dataset(e.to_string()))?;
    for (d, prefix, files) in [
        (&ds_out, format!("{}/", o.dataset), dataset_files),
        (&out, String::new(), session_files),
    ] {
        for (rel, bytes) in files {
            let shown = format!("{prefix}{rel}");
            if d.exists(&rel) {
                kept.push(shown);
                continue;
            }
            d.write(&rel, &bytes)
                .map_err(|e| CaptureError::Write(e.to_string()))?;
            written.push(shown);
        }
    }
    Ok(InitOutcome { written, kept })
}

/// The per-joint values of `init` as typed: `joints` (1–3), the length list (mm; one value
/// for every joint or one per joint), the colour list (one per joint; `None`: the first
/// `joints` of [`DEFAULT_COLOURS`]) and the pattern `CxR`; the rest as given. A list whose
/// count disagrees with `joints` is an error naming that list and its values.
pub fn options_from_text(
    joints: usize,
    length_mm: &str,
    colours: Option<&str>,
    pattern: &str,
    rest: InitOptions,
) -> Result<InitOptions, CaptureError> {
    if !(1..=3).contains(&joints) {
        return Err(bad("--joints", joints, "1 to 3 joints"));
    }
    let mut lengths = length_mm
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<Vec<f64>, _>>()
        .map_err(|_| {
            bad(
                "--length-mm",
                length_mm,
                "a number or a comma list of numbers",
            )
        })?;
    let disagrees = |name: &'static str, value: &str, n: usize, hint: &str| {
        let values = count(n as u64, "value");
        bad(
            name,
            value,
            &format!("{values} but --joints is {joints} ({hint})"),
        )
    };
    if lengths.len() == 1 {
        lengths = vec![lengths[0]; joints];
    } else if lengths.len() != joints {
        return Err(disagrees(
            "--length-mm",
            length_mm,
            lengths.len(),
            "one length for every joint, or one per joint",
        ));
    }
    let colours: Vec<String> = match colours {
        Some(text) => {
            let list: Vec<String> = text.split(',').map(|c| c.trim().to_string()).collect();
            if list.len() != joints {
                return Err(disagrees(
                    "--colours",
                    text,
                    list.len(),
                    "one colour per joint, base first",
                ));
            }
            list
        }
        None => DEFAULT_COLOURS
            .iter()
            .take(joints)
            .map(|c| c.to_string())
            .collect(),
    };
    let corners = pattern
        .split_once(['x', 'X'])
        .and_then(|(c, r)| Some([c.trim().parse().ok()?, r.trim().parse().ok()?]))
        .ok_or_else(|| bad("--pattern", pattern, "expected CxR, e.g. 19x11"))?;
    Ok(InitOptions {
        lengths_mm: lengths,
        colours,
        pattern_corners: corners,
        ..rest
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gz(bytes: &[u8]) -> Vec<u8> {
        use std::io::Write as _;
        let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        e.write_all(bytes).unwrap();
        e.finish().unwrap()
    }

    #[test]
    fn the_copied_calibration_is_named_by_its_format() {
        let yml = b"%YAML:1.0\n---\nimage_width: 640\n";
        let xml = b"\xef\xbb\xbf  <?xml version=\"1.0\"?>\n<opencv_storage>\n";
        let json = b"\n{\n  \"image_width\": 640\n}\n";
        let ros = b"image_width: 640\ndistortion_model: plumb_bob\n";
        assert_eq!(camera_file_name(yml), "camera.yml");
        assert_eq!(camera_file_name(xml), "camera.xml");
        assert_eq!(camera_file_name(json), "camera.json");
        assert_eq!(camera_file_name(ros), "camera.yml");
        assert_eq!(camera_file_name(&gz(yml)), "camera.yml.gz");
        assert_eq!(camera_file_name(&gz(xml)), "camera.xml.gz");
        assert_eq!(camera_file_name(&gz(json)), "camera.json.gz");
        let o = InitOptions::default();
        assert!(rig_toml(&o, "camera.xml.gz").contains("calibration = \"camera.xml.gz\""));
    }

    fn text(
        joints: usize,
        length_mm: &str,
        colours: Option<&str>,
    ) -> Result<InitOptions, CaptureError> {
        options_from_text(joints, length_mm, colours, "19x11", InitOptions::default())
    }

    #[test]
    fn a_list_that_disagrees_with_joints_is_named_with_its_values() {
        let e = text(3, "6,7", None).unwrap_err().to_string();
        assert_eq!(
            e,
            "invalid parameter --length-mm = 6,7: 2 values but --joints is 3 (one length for every joint, or one per joint)"
        );
        let e = text(2, "6,7,8", Some("red,green,blue"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("invalid parameter --length-mm = 6,7,8: 3 values but --joints is 2"),
            "{e}"
        );
        let e = text(2, "6", Some("red,green,blue"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "invalid parameter --colours = red,green,blue: 3 values but --joints is 2 (one colour per joint, base first)"
        );
        let e = text(2, "6", Some("red")).unwrap_err().to_string();
        assert!(
            e.starts_with("invalid parameter --colours = red: 1 value but --joints is 2"),
            "{e}"
        );
        // One length for all joints; the default colours cut to the joints.
        let o = text(2, "6", None).unwrap();
        assert_eq!(o.lengths_mm, [6.0, 6.0]);
        assert_eq!(o.colours, ["red", "green"]);
        let o = text(3, "6,7,8", Some("cyan, red ,blue")).unwrap();
        assert_eq!(o.lengths_mm, [6.0, 7.0, 8.0]);
        assert_eq!(o.colours, ["cyan", "red", "blue"]);
        // Options built directly: the count is named in words.
        let o = InitOptions {
            lengths_mm: vec![6.0, 7.0],
            ..InitOptions::default()
        };
        assert_eq!(
            o.validate().unwrap_err().to_string(),
            "invalid parameter --colours = red: 1 colour for 2 joints (one colour per joint length)"
        );
    }

    #[test]
    fn counts_are_said_in_words() {
        assert_eq!(count(0, "capture"), "0 captures");
        assert_eq!(count(1, "capture"), "1 capture");
        assert_eq!(count(2, "frame file"), "2 frame files");
    }
}
