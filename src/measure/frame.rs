//! One frame: decode, pattern check and balance, per-joint centre line, mapping and fit.

use super::board::BoardMap;
use super::line_screen::LineScreen;
use super::segment::{centre_line, coarse_regions, CentreLine, Classifier, LineSettings};
use super::MeasureError;
use crate::cv::imgproc::{decode, jpeg_truncated, Frame};
use crate::dataset::{JointSpec, Rig};
use crate::fit::{
    assess_arc, fit_chain, measure_arc, ArcMeasurement, ArcSettings, ArcStatus, ChainFit,
    ChainMarker, ChainSettings, MarkerTrace, Method, UNCERTAIN_PREFIX,
};
use nalgebra::Point2;
use serde::Serialize;
use std::time::{Duration, Instant};

/// Measurement settings.
#[derive(Debug, Clone, Serialize)]
pub struct MeasureSettings {
    /// The arc fit used for `bend_deg`.
    pub method: Method,
    /// Find the pattern in every frame instead of once per dataset.
    pub pattern_per_frame: bool,
    /// Gaussian σ of the light denoise on the marker regions (px).
    pub denoise_sigma_px: f64,
    /// Write one overlay PNG per frame.
    pub overlays: bool,
    /// A joint whose estimated 1σ bend-angle uncertainty exceeds this (deg) is flagged.
    pub max_bend_sigma_deg: f64,
    /// Fit adjacent joints of a module together, joined by their vertebrae
    /// ([`crate::fit::fit_chain`]); off = every joint on its own.
    pub chain: bool,
    /// Read each joint's bend also from the outlines of the vertebrae it joins and combine the
    /// two readings ([`super::vertebrae`]); off = the marker alone.
    pub vertebrae: bool,
}

impl Default for MeasureSettings {
    fn default() -> Self {
        MeasureSettings {
            method: Method::Geometric,
            pattern_per_frame: false,
            denoise_sigma_px: 0.5,
            overlays: false,
            max_bend_sigma_deg: DEFAULT_MAX_BEND_SIGMA_DEG,
            chain: true,
            vertebrae: true,
        }
    }
}

/// Everything fixed for a dataset run.
pub struct Setup {
    /// The dataset's rig (joints, colours, module).
    pub rig: Rig,
    /// The pattern's mapping from pixels to millimetres on the marker plane.
    pub board: BoardMap,
    /// How frames are measured.
    pub settings: MeasureSettings,
}

/// One joint of one frame.
#[derive(Debug, Clone, Serialize)]
pub struct JointResult {
    /// Joint number, 1 = base.
    pub joint: usize,
    /// The marker colour of rig.toml.
    pub colour: String,
    /// The joint's arc measurement (angle, σ, status).
    pub arc: ArcMeasurement,
    /// θ by the dissertation's Kåsa fit on the same centre-line points, for comparison; NaN
    /// when the joint failed.
    pub kasa_bend_deg: f64,
    /// How `arc` was fitted: "single" (this marker alone) or "chain" (with its neighbours),
    /// "single+vertebrae" or "chain+vertebrae" when combined with the vertebrae's reading.
    pub fit: &'static str,
    /// Total length of the gaps in the marker's ink that were bridged (mm; left out of the
    /// fit); NaN when the marker was not found.
    pub gap_mm: f64,
    /// Share of the marker's length with washed-out pixels (saturated or a highlight) in its
    /// band; NaN when the marker was not found.
    pub washed_fraction: f64,
    /// Which way the joint bends ([`bend_directions`]): +1 counter-clockwise, −1 clockwise,
    /// seen from the camera going from the module's base to its tip, however small the bend
    /// (angles.csv shows it only beyond 2σ); NaN when it cannot be told (a module of one joint,
    /// a failed joint, no other marker measured in the frame).
    pub bend_dir: f64,
    /// On a module of several joints, the base joint's and the tip joint's outer marker end
    /// (board mm, the end away from the neighbouring marker): across a folder the base's stays
    /// put (the base is clamped) and the tip's moves ([`super::run`] checks the order).
    #[serde(skip)]
    pub outer_end_mm: Option<Point2<f64>>,
    /// Centre-line points (px), kept for overlays only.
    #[serde(skip)]
    pub centre_px: Vec<Point2<f64>>,
    /// The marker's own reading of the bend (°) and its σ, before the vertebrae's reading was
    /// combined with it (the same as `arc` when there is none); NaN when the joint failed.
    pub marker_bend_deg: f64,
    /// σ of `marker_bend_deg` (°).
    pub marker_sigma_deg: f64,
    /// The bend read from the outlines of the two vertebrae the joint joins (°, the sign of
    /// `marker_bend_deg`'s turn); NaN when they were not read.
    pub vertebrae_bend_deg: f64,
    /// σ of `vertebrae_bend_deg` (°).
    pub vertebrae_sigma_deg: f64,
    /// The combined reading turns the other way from the marker's arc (a bend within its σ of
    /// zero): [`bend_directions`] reverses the arc's direction.
    #[serde(skip)]
    pub turn_reversed: bool,
}

/// Fewest strict-mask pixels for a marker to count as found.
const MIN_MARKER_PIXELS: usize = 30;
/// Fewest coarse-grid hits of a colour to look at it at full resolution.
const MIN_COARSE_HITS: usize = 3;
/// Fit RMS above this (px, converted with the pattern's scale) flags a joint: clean centre
/// lines fit to 0.02–0.2 px even under the hard synthetic conditions.
const MAX_FIT_RMSE_PX: f64 = 0.35;
/// Default uncertainty limit: the estimate runs 1.1–1.5× below the errors seen on synthetic
/// truth (scripts/bench_results.md), so 0.4° keeps the unflagged joints' RMS under the 0.6°
/// of the hard acceptance conditions; the moderate conditions' 3 mm joints estimate ≤ 0.28°.
pub const DEFAULT_MAX_BEND_SIGMA_DEG: f64 = 0.4;
/// Pattern contrast in a frame, as a fraction of the contrast when the pattern was found.
pub(super) const MIN_FRAME_CONTRAST: f64 = 0.4;

use crate::numeric::stats::upper_median as median;

/// Decodes `bytes` into a frame, with the truncation check libjpeg lacks.
pub fn decode_frame(bytes: &[u8]) -> Result<Frame, MeasureError> {
    if jpeg_truncated(bytes) {
        return Err(MeasureError::Truncated { bytes: bytes.len() });
    }
    decode(bytes).map_err(|e| MeasureError::Decode(e.to_string()))
}

/// Median white BGR and luma contrast of the board's square samples in this frame.
pub(super) fn sample_squares(board: &BoardMap, f: &Frame) -> ([f64; 3], f64) {
    let (w, h) = (f.width() as i64, f.height() as i64);
    let bgr = f.bgr();
    let r = ((0.12 * board.px_per_mm * board.square_mm).round() as i64).max(1);
    let mut white = [Vec::new(), Vec::new(), Vec::new()];
    let mut light_l = Vec::new();
    let mut dark_l = Vec::new();
    let side = (2 * r + 1) as usize;
    // Sums of whole bytes: exact in integers, and the same f64 as summing them as f64.
    let n = (side * side) as f64;
    for s in &board.squares {
        let (cx, cy) = (s.px.x.round() as i64, s.px.y.round() as i64);
        if cx - r < 0 || cy - r < 0 || cx + r >= w || cy + r >= h {
            continue;
        }
        let mut acc = [0u64; 3];
        for y in cy - r..=cy + r {
            let i = ((y * w + cx - r) * 3) as usize;
            for p in bgr[i..i + 3 * side].chunks_exact(3) {
                acc[0] += p[0] as u64;
                acc[1] += p[1] as u64;
                acc[2] += p[2] as u64;
            }
        }
        let m = [acc[0] as f64 / n, acc[1] as f64 / n, acc[2] as f64 / n];
        let luma = 0.114 * m[0] + 0.587 * m[1] + 0.299 * m[2];
        if s.light {
            for c in 0..3 {
                white[c].push(m[c]);
            }
            light_l.push(luma);
        } else {
            dark_l.push(luma);
        }
    }
    let wb = [
        median(&mut white[0]),
        median(&mut white[1]),
        median(&mut white[2]),
    ];
    let contrast = median(&mut light_l) - median(&mut dark_l);
    (wb, contrast)
}

/// Measures one decoded frame against a dataset setup.
pub fn measure_frame(setup: &Setup, frame: &Frame) -> Result<Vec<JointResult>, MeasureError> {
    measure_frame_with(setup, frame, &mut StageTimes::default())
}

/// [`measure_frame`] with the time spent in each of its stages (for the live-speed benchmark).
pub fn measure_frame_timed(
    setup: &Setup,
    frame: &Frame,
) -> (Result<Vec<JointResult>, MeasureError>, StageTimes) {
    let mut t = StageTimes::default();
    let r = measure_frame_with(setup, frame, &mut t);
    (r, t)
}

/// Time per stage of [`measure_frame`]. A joint whose marker is not found skips the later
/// stages; their time then counts towards the stage before.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// White balance from the pattern's squares and the pattern-visible check.
    pub white_balance: Duration,
    /// Colour classes and the coarse search for each marker's region.
    pub coarse_search: Duration,
    /// Each marker's region (light denoise) and its centre line.
    pub centre_lines: Duration,
    /// Centre-line pixels → mm through the pattern, and the arc fits.
    pub mapping_and_fits: Duration,
    /// The vertebra-chain refit of adjacent joints.
    pub chain_refit: Duration,
}

impl StageTimes {
    /// Adds another frame's times to these.
    pub fn add(&mut self, o: &StageTimes) {
        self.white_balance += o.white_balance;
        self.coarse_search += o.coarse_search;
        self.centre_lines += o.centre_lines;
        self.mapping_and_fits += o.mapping_and_fits;
        self.chain_refit += o.chain_refit;
    }

    /// (stage name, time), in the order the stages run.
    pub fn named(&self) -> [(&'static str, Duration); 5] {
        [
            ("white balance, pattern check", self.white_balance),
            ("coarse marker search", self.coarse_search),
            ("centre lines", self.centre_lines),
            ("pixel -> mm, arc fits", self.mapping_and_fits),
            ("chain refit", self.chain_refit),
        ]
    }
}

/// Adds the time since its last lap to a stage's slot.
struct Stopwatch {
    clock: Instant,
}

impl Stopwatch {
    /// Adds the time since the last lap to `slot` and starts the next lap.
    fn lap(&mut self, slot: &mut Duration) {
        let now = Instant::now();
        *slot += now - self.clock;
        self.clock = now;
    }
}

/// Measures every joint of `frame`, adding each stage's time to `times`.
fn measure_frame_with(
    setup: &Setup,
    frame: &Frame,
    times: &mut StageTimes,
) -> Result<Vec<JointResult>, MeasureError> {
    let mut watch = Stopwatch {
        clock: Instant::now(),
    };
    let white = check_frame(setup, frame)?;
    watch.lap(&mut times.white_balance);
    let m = FrameMeasure::new(setup, frame, white);
    let regions = m.coarse_regions();
    watch.lap(&mut times.coarse_search);
    let mut out = Vec::new();
    // Per joint: its centre-line points and ends (mm), when it got as far as a fit.
    let mut fitted: Vec<Option<MarkerTrace>> = Vec::new();
    // Per joint: the uncertainty its residuals cannot show (deg), and warnings to add whatever
    // fit (single or chain) it ends with.
    let mut extra_sigma = vec![0.0; setup.rig.joints.len()];
    let mut notes: Vec<Vec<String>> = vec![Vec::new(); setup.rig.joints.len()];
    for (k, joint) in setup.rig.joints.iter().enumerate() {
        let j = m.measure_joint(k, joint, regions[k], &mut watch, times)?;
        out.push(j.result);
        fitted.push(j.trace);
        extra_sigma[k] = j.extra_sigma_deg;
        notes[k] = j.notes;
    }
    watch.lap(&mut times.mapping_and_fits);
    if setup.settings.chain && setup.settings.method == Method::Geometric {
        refine_chains(setup, &fitted, &extra_sigma, &mut out);
    }
    for j in out.iter_mut() {
        j.marker_bend_deg = j.arc.bend_deg;
        j.marker_sigma_deg = j.arc.bend_sigma_deg;
    }
    if setup.settings.vertebrae {
        read_vertebrae(setup, frame, &fitted, &mut out);
    }
    add_notes(&mut out, notes);
    low_resolution_notes(setup.board.px_per_mm, &mut out);
    bend_directions(setup.board.camera_side(), &fitted, &mut out);
    outer_ends(&fitted, &mut out);
    watch.lap(&mut times.chain_refit);
    Ok(out)
}

/// Sets the base and the tip joint's `outer_end_mm` on a module of several joints, when that
/// joint is ok: of its marker's two extracted ends, the one farther from the neighbouring
/// marker's middle.
fn outer_ends(fitted: &[Option<MarkerTrace>], out: &mut [JointResult]) {
    let n = out.len();
    if n < 2 {
        return;
    }
    let middle = |k: usize| -> Option<Point2<f64>> {
        let (_, ends) = fitted[k].as_ref()?;
        Some(Point2::from((ends[0].coords + ends[1].coords) / 2.0))
    };
    for (k, neighbour) in [(0, 1), (n - 1, n - 2)] {
        let (Some((_, ends)), Some(m)) = (fitted[k].as_ref(), middle(neighbour)) else {
            continue;
        };
        // A flagged marker may be partly hidden or washed out at its end: only an ok one's end.
        if out[k].arc.status != ArcStatus::Ok {
            continue;
        }
        let far = if (ends[0] - m).norm() >= (ends[1] - m).norm() {
            ends[0]
        } else {
            ends[1]
        };
        out[k].outer_end_mm = Some(far);
    }
}

/// Sets each joint's `bend_dir`: the sign of its turn seen from the camera, going from the
/// module's base to its tip (rig.toml lists the joints base first). A joint's direction along
/// the module is its marker's chord (between its extracted ends) oriented toward the next
/// marker (away from the previous one for the tip joint); it turns counter-clockwise when its
/// circle's centre lies to the left of that chord. In the board frame (x, y) that is the sign
/// of the cross product, times `camera_side` (+1 when the camera is on the board's +z side).
/// A module of one joint has no base-to-tip order to read, a failed joint no turn, and a joint
/// with no other measured marker in the frame no direction along the module: NaN. The sign is
/// kept however small the bend (summary.csv averages signed angles without bias); angles.csv
/// shows it only where the bend is at least twice its `bend_sigma_deg`.
fn bend_directions(camera_side: f64, fitted: &[Option<MarkerTrace>], out: &mut [JointResult]) {
    let n = out.len();
    if n < 2 {
        return;
    }
    // The middles of the markers that were measured (a failed marker may be stray pixels).
    let middles: Vec<Option<Point2<f64>>> = (0..n)
        .map(|k| {
            let (_, ends) = fitted[k].as_ref()?;
            (out[k].arc.status != ArcStatus::Failed)
                .then(|| Point2::from((ends[0].coords + ends[1].coords) / 2.0))
        })
        .collect();
    let middle = |k: usize| middles[k];
    for k in 0..n {
        let j = &out[k];
        let (Some((_, ends)), Some(m)) = (fitted[k].as_ref(), middle(k)) else {
            continue;
        };
        let Some(centre) = j.arc.circle.and_then(|c| c.centre()) else {
            continue;
        };
        if j.arc.status == ArcStatus::Failed {
            continue;
        }
        // Toward the tip: the next found marker, else away from the previous one.
        let toward = match ((k + 1..n).find_map(middle), (0..k).rev().find_map(middle)) {
            (Some(next), _) => next - m,
            (None, Some(prev)) => m - prev,
            (None, None) => continue,
        };
        let mut chord = ends[1] - ends[0];
        if chord.dot(&toward) < 0.0 {
            chord = -chord;
        }
        let to_centre = centre - m;
        let cross = chord.x * to_centre.y - chord.y * to_centre.x;
        if cross != 0.0 && cross.is_finite() {
            let reversed = if out[k].turn_reversed { -1.0 } else { 1.0 };
            out[k].bend_dir = cross.signum() * camera_side * reversed;
        }
    }
}

/// The frame's size against the calibration's and the pattern's contrast in it against the
/// contrast where it was found; the white of its squares (BGR) when both pass.
fn check_frame(setup: &Setup, frame: &Frame) -> Result<[f64; 3], MeasureError> {
    let cam = setup.board.camera();
    if frame.width() != cam.width_px || frame.height() != cam.height_px {
        return Err(MeasureError::Size {
            width: frame.width(),
            height: frame.height(),
            cal_width: cam.width_px,
            cal_height: cam.height_px,
        });
    }
    let board = &setup.board;
    let (white, contrast) = sample_squares(board, frame);
    let needed = MIN_FRAME_CONTRAST * board.contrast;
    if contrast.is_nan() || needed.is_nan() || contrast < needed {
        return Err(MeasureError::PatternHidden {
            found: if contrast.is_finite() { contrast } else { 0.0 },
            needed,
        });
    }
    if let Some(max_chroma) = colourless(frame) {
        return Err(MeasureError::NoColour { max_chroma });
    }
    Ok(white)
}

/// The lowest pattern scale (px/mm) the measurement is tested at: 10 px/mm still reads a clean
/// 6 mm marker within 0.05°; at 9 px/mm a 0.5 mm wide marker (4–5 px) reads as partly washed
/// out, at 8.5 px/mm its pieces join other pixels of its colour, and at 8 px/mm it is not
/// found at all.
pub const MIN_PX_PER_MM: f64 = 10.0;

/// Below [`MIN_PX_PER_MM`], every joint says so: a measured one becomes a warning, a failed one
/// gets the likely cause beside its reason.
fn low_resolution_notes(px_per_mm: f64, out: &mut [JointResult]) {
    if px_per_mm >= MIN_PX_PER_MM {
        return;
    }
    let note = format!(
        "the pattern maps {px_per_mm:.1} px/mm here, below the {MIN_PX_PER_MM} px/mm the \
         measurement is tested at (a marker a few pixels wide): move the camera closer or zoom in"
    );
    for j in out.iter_mut() {
        j.arc.warn(&note);
    }
}

/// A pixel whose channels spread (max − min) by more than this many levels has colour; a
/// greyscale image saved as colour, even through JPEG, stays within a few levels, while a
/// marker's ink spreads by tens.
const GREY_SPREAD_LEVELS: u8 = 10;

/// `Some(largest spread)` when no pixel of a 1-in-4 grid (each way) has colour beyond
/// [`GREY_SPREAD_LEVELS`]: the frame is a greyscale image. Stops at the first coloured pixel.
fn colourless(frame: &Frame) -> Option<u8> {
    let (w, h) = (frame.width() as usize, frame.height() as usize);
    let bgr = frame.bgr();
    let mut max_spread = 0u8;
    for y in (0..h).step_by(4) {
        for x in (0..w).step_by(4) {
            let i = 3 * (y * w + x);
            let p = &bgr[i..i + 3];
            let spread = p[0].max(p[1]).max(p[2]) - p[0].min(p[1]).min(p[2]);
            if spread > GREY_SPREAD_LEVELS {
                return None;
            }
            max_spread = max_spread.max(spread);
        }
    }
    Some(max_spread)
}

/// Adds each joint's notes to its reason (a warning unless it failed), whatever fit it ended
/// with; a failed joint loses its Kåsa angle.
fn add_notes(out: &mut [JointResult], notes: Vec<Vec<String>>) {
    for (j, notes) in out.iter_mut().zip(notes) {
        for n in notes {
            j.arc.warn(&n);
        }
        // A failed joint has no measurement, by Kåsa either: its centre line is not the marker's.
        if j.arc.status == ArcStatus::Failed {
            j.kasa_bend_deg = f64::NAN;
        }
    }
}

/// One joint's single fit, with what the chain refit and the notes need.
struct JointMeasured {
    result: JointResult,
    /// Its centre-line points and ends (mm), when it got as far as a fit.
    trace: Option<MarkerTrace>,
    /// The uncertainty its residuals cannot show (deg).
    extra_sigma_deg: f64,
    /// Warnings to add whatever fit (single or chain) it ends with.
    notes: Vec<String>,
}

/// A marker's centre line mapped to millimetres on the marker plane.
struct MarkerMm {
    /// Centre-line points with the washed-out samples masked, and at face value.
    pts: Vec<Point2<f64>>,
    raw: Vec<Point2<f64>>,
    ends: Vec<Point2<f64>>,
    /// Total length of the bridged gaps.
    gap_mm: f64,
}

/// What the per-joint steps of one frame share: the setup, the frame and its colour classes.
struct FrameMeasure<'a> {
    setup: &'a Setup,
    frame: &'a Frame,
    cls: Classifier,
    /// Growth of the coarse regions (px).
    margin: i32,
}

impl<'a> FrameMeasure<'a> {
    /// Colour classes balanced to the pattern's `white`.
    fn new(setup: &'a Setup, frame: &'a Frame, white: [f64; 3]) -> Self {
        let ranges: Vec<_> = setup
            .rig
            .joints
            .iter()
            .filter_map(|j| j.colour.range())
            .collect();
        let cls = Classifier::new(ranges, white);
        let margin = (0.5 * setup.board.px_per_mm).ceil() as i32 + 4;
        FrameMeasure {
            setup,
            frame,
            cls,
            margin,
        }
    }

    /// True when frame pixel (x, y) is on a visible edge of the pattern ([`on_pattern_edge`]).
    fn edge(&self, x: f64, y: f64) -> bool {
        on_pattern_edge(&self.setup.board, self.frame, x, y)
    }

    /// Each joint's coarse region of its colour.
    fn coarse_regions(&self) -> Vec<Option<(i32, i32, i32, i32)>> {
        let (setup, board, frame) = (self.setup, &self.setup.board, self.frame);
        let (w, h) = (frame.width() as usize, frame.height() as usize);
        // Pieces of one marker lie within half its length of each other.
        let join: Vec<f64> = setup
            .rig
            .joints
            .iter()
            .map(|j| 0.5 * j.marker_length_mm * board.px_per_mm)
            .collect();
        coarse_regions(
            &self.cls,
            frame.bgr(),
            w,
            h,
            self.margin,
            MIN_COARSE_HITS,
            &join,
            &|x, y| self.edge(x, y),
        )
    }

    /// Centre-line pixels → mm on the marker plane.
    fn to_mm(&self, p: &Point2<f64>) -> Option<Point2<f64>> {
        self.setup
            .board
            .pixel_to_plane_mm(*p, self.setup.rig.pattern.marker_height_mm)
    }

    /// The arc settings of joint `joint` at the pattern's scale.
    fn arc_settings(&self, joint: &JointSpec) -> ArcSettings {
        let board = &self.setup.board;
        let mut settings = ArcSettings::for_joint(joint.length_mm, joint.marker_length_mm);
        settings.max_rmse_mm = MAX_FIT_RMSE_PX / board.px_per_mm;
        settings.max_bend_sigma_deg = self.setup.settings.max_bend_sigma_deg;
        settings.edge_bias_mm = EDGE_BIAS_PX / board.px_per_mm;
        settings
    }

    /// Measures joint `k` in its coarse region: centre line, mapping to mm and the single fit.
    fn measure_joint(
        &self,
        k: usize,
        joint: &JointSpec,
        region: Option<(i32, i32, i32, i32)>,
        watch: &mut Stopwatch,
        times: &mut StageTimes,
    ) -> Result<JointMeasured, MeasureError> {
        let (setup, board) = (self.setup, &self.setup.board);
        let mut settings = self.arc_settings(joint);
        let colour = joint.colour.label();
        let failed = |reason: String| JointMeasured {
            result: JointResult {
                joint: k + 1,
                colour: colour.clone(),
                arc: ArcMeasurement::failed(setup.settings.method, 0, reason),
                kasa_bend_deg: f64::NAN,
                fit: FIT_SINGLE,
                gap_mm: f64::NAN,
                washed_fraction: f64::NAN,
                bend_dir: f64::NAN,
                outer_end_mm: None,
                centre_px: Vec::new(),
                marker_bend_deg: f64::NAN,
                marker_sigma_deg: f64::NAN,
                vertebrae_bend_deg: f64::NAN,
                vertebrae_sigma_deg: f64::NAN,
                turn_reversed: false,
            },
            trace: None,
            extra_sigma_deg: 0.0,
            notes: Vec::new(),
        };
        let Some(rect) = region else {
            return Ok(failed(format!("marker colour {colour} not found")));
        };
        let max_gap_mm = MAX_GAP_MM.max(MAX_GAP_SHARE * joint.marker_length_mm);
        let Some(line) = self.marker_line(k, joint, rect, max_gap_mm)? else {
            return Ok(failed(format!(
                "marker colour {colour} not found (fewer than {MIN_MARKER_PIXELS} pixels \
                 inside a band of the colour, off the pattern's edges)"
            )));
        };
        watch.lap(&mut times.centre_lines);
        let mm = self.line_mm(&line);
        // How much the washed-out pixels can move the angle: the change when they are taken
        // at face value instead of masked (the masked centres are unbiased only for a
        // symmetric band, and the highlight's flank below the washed-out level is not masked).
        let extra_sigma_deg =
            washed_sensitivity_deg(&mm.pts, &mm.raw, setup.settings.method, &settings);
        settings.extra_sigma_deg = extra_sigma_deg;
        if setup.settings.method == Method::Kasa {
            settings.method_bias_deg = kasa_bias_deg(&mm, &settings);
        }
        let notes = line_notes(&line, extra_sigma_deg, max_gap_mm, board.px_per_mm);
        let arc = measure_arc(&mm.pts, &mm.ends, setup.settings.method, &settings);
        let trace = if let [a, b] = mm.ends[..] {
            Some((mm.pts.clone(), [a, b]))
        } else {
            None
        };
        let kasa = kasa_bend_deg(&mm, setup.settings.method, settings, &arc);
        Ok(JointMeasured {
            result: JointResult {
                joint: k + 1,
                colour,
                arc,
                kasa_bend_deg: kasa,
                fit: FIT_SINGLE,
                gap_mm: mm.gap_mm,
                washed_fraction: line.washed_fraction,
                bend_dir: f64::NAN,
                outer_end_mm: None,
                centre_px: line.points_px,
                marker_bend_deg: f64::NAN,
                marker_sigma_deg: f64::NAN,
                vertebrae_bend_deg: f64::NAN,
                vertebrae_sigma_deg: f64::NAN,
                turn_reversed: false,
            },
            trace,
            extra_sigma_deg,
            notes,
        })
    }

    /// The centre line of joint `k`'s marker in its coarse region `rect`, padded by what the
    /// coarse search may not have seen (light denoise).
    fn marker_line(
        &self,
        k: usize,
        joint: &JointSpec,
        rect: (i32, i32, i32, i32),
        max_gap_mm: f64,
    ) -> Result<Option<CentreLine>, MeasureError> {
        let (setup, board) = (self.setup, &self.setup.board);
        let line_settings = LineSettings {
            min_pixels: MIN_MARKER_PIXELS,
            max_gap_px: max_gap_mm * board.px_per_mm,
            reach_px: REACH_SHARE * joint.marker_length_mm * board.px_per_mm,
        };
        let pad = unseen_pad_px(
            rect,
            self.margin,
            joint.marker_length_mm * board.px_per_mm,
            line_settings.reach_px,
        );
        let (rect, bytes) = self.frame.region_bgr(
            rect.0 - pad,
            rect.1 - pad,
            rect.2 + 2 * pad,
            rect.3 + 2 * pad,
            setup.settings.denoise_sigma_px,
        )?;
        // Most of the region's pixels are cleared of the pattern's lines by the region's
        // screen; the exact test runs for the rest (the same answers, less undistortion).
        let s = board.square_mm;
        let near = EDGE_FRINGE_PX / (board.px_per_mm * s);
        let screen = LineScreen::new(|p| board.pixel_to_plane_mm(p, 0.0), rect);
        let edge = |x: f64, y: f64| {
            !screen.as_ref().is_some_and(|sc| sc.clear(x, y, s, near)) && self.edge(x, y)
        };
        Ok(centre_line(
            &self.cls,
            k,
            rect,
            &bytes,
            &line_settings,
            &edge,
        ))
    }

    /// The centre line's points (masked and at face value), ends and bridged gaps in mm.
    fn line_mm(&self, line: &CentreLine) -> MarkerMm {
        let to_mm = |p: &Point2<f64>| self.to_mm(p);
        let (pts, raw): (Vec<Point2<f64>>, Vec<Point2<f64>>) = line
            .points_px
            .iter()
            .zip(&line.raw_points_px)
            .filter_map(|(p, r)| Some((to_mm(p)?, to_mm(r)?)))
            .unzip();
        let ends: Vec<Point2<f64>> = line.ends_px.iter().filter_map(to_mm).collect();
        let gap_mm: f64 = line
            .gaps_px
            .iter()
            .filter_map(|g| Some((to_mm(&g[1])? - to_mm(&g[0])?).norm()))
            // An empty f64 sum is −0.0, printed "-0.000".
            .fold(0.0, |a, b| a + b);
        MarkerMm {
            pts,
            raw,
            ends,
            gap_mm,
        }
    }
}

/// The warnings of a centre line: washed out over much of its length, or split by a gap too
/// long to bridge.
fn line_notes(
    line: &CentreLine,
    extra_sigma_deg: f64,
    max_gap_mm: f64,
    px_per_mm: f64,
) -> Vec<String> {
    let mut notes = Vec::new();
    if line.washed_fraction > MAX_WASHED_FRACTION {
        notes.push(format!(
            "marker partly washed out: {:.0} % of its length reads as white light or clipped \
             pixels over the ink — a highlight, or colour lost to strong JPEG compression or \
             blur (masked; ±{:.2}° for it in bend_sigma_deg)",
            100.0 * line.washed_fraction,
            extra_sigma_deg
        ));
    }
    if let Some(g) = line.split_gap_px {
        notes.push(format!(
            "marker split by a gap of {:.2} mm (longer than the {max_gap_mm:.2} mm bridged): \
             only its longest part is measured",
            g / px_per_mm
        ));
    }
    notes
}

/// |θ(Kåsa) − θ(geometric)| (deg) on a marker's points, without RMS or σ limits: the Kåsa
/// fit's bias there ([`ArcSettings::method_bias_deg`]); 0 when either fit fails.
fn kasa_bias_deg(mm: &MarkerMm, settings: &ArcSettings) -> f64 {
    let mut plain = *settings;
    plain.max_rmse_mm = f64::INFINITY;
    plain.max_bend_sigma_deg = f64::INFINITY;
    let theta = |m: Method| {
        let a = measure_arc(&mm.pts, &mm.ends, m, &plain);
        (a.status != ArcStatus::Failed).then_some(a.bend_deg)
    };
    match (theta(Method::Kasa), theta(Method::Geometric)) {
        (Some(k), Some(g)) if (k - g).is_finite() => (k - g).abs(),
        _ => 0.0,
    }
}

/// θ by the dissertation's Kåsa fit on the same points, for comparison (`arc`'s own when it is
/// the Kåsa fit); NaN when that fit fails.
fn kasa_bend_deg(
    mm: &MarkerMm,
    method: Method,
    settings: ArcSettings,
    arc: &ArcMeasurement,
) -> f64 {
    if method == Method::Kasa {
        arc.bend_deg
    } else {
        // The comparison is the dissertation's fit as it stands: no RMS or σ limits.
        let mut plain = settings;
        plain.max_rmse_mm = f64::INFINITY;
        plain.max_bend_sigma_deg = f64::INFINITY;
        let a = measure_arc(&mm.pts, &mm.ends, Method::Kasa, &plain);
        if a.status == ArcStatus::Failed {
            f64::NAN
        } else {
            a.bend_deg
        }
    }
}

/// 1σ of a systematic shift of a marker's whole centre line along its normal (px), in its
/// bend angle's uncertainty ([`crate::fit::edge_bias_sigma_deg`]): the ink centroid moves with
/// shading across the band, an asymmetric blur and demosaicing alike at every station, which
/// no residual shows. The largest per-dataset bias of the moderate accuracy benchmark (0.086°
/// on 3 mm joints bent up to 40° at 20 px/mm, scripts/bench_results.md) would be a 0.18 px
/// shift if it had no other cause; 0.1 px is the budget.
const EDGE_BIAS_PX: f64 = 0.1;
/// Gaps in a marker's ink up to this length (mm), or [`MAX_GAP_SHARE`] of the marker if more,
/// are bridged: hand-painted lines skip over 0.1–0.4 mm here and there.
const MAX_GAP_MM: f64 = 0.5;
const MAX_GAP_SHARE: f64 = 0.15;
/// The profiles reach this share of the marker's length beyond its strict pixels at each end
/// (ink a highlight washed the colour out of, still seen in the profiles' known samples).
const REACH_SHARE: f64 = 0.6;
/// A marker with washed-out pixels (saturated, or a highlight's white light) over more than
/// this share of its length is flagged.
const MAX_WASHED_FRACTION: f64 = 0.25;
/// A pixel this close (px) to a grid line of the pattern where both squares beside the line
/// still show the pattern is on a visible pattern edge: any colour there is a fringe.
const EDGE_FRINGE_PX: f64 = 3.0;

/// How far (px) to grow a marker's coarse region `rect` (its hits' bounding box grown by
/// `margin`) on every side so that it holds the whole marker of arc length `marker_px`: the
/// part the coarse search did not see (a piece past a painted gap, ink a highlight washed the
/// colour out of) is at most the marker's length less the diagonal of what it saw, at one end
/// or the other, and never further than the profiles reach (`reach_px` beyond the strict
/// pixels). A marker seen whole gets no pad, so its stations stay clipped near its ends.
fn unseen_pad_px(rect: (i32, i32, i32, i32), margin: i32, marker_px: f64, reach_px: f64) -> i32 {
    let seen_px =
        f64::from((rect.2 - 2 * margin).max(0)).hypot(f64::from((rect.3 - 2 * margin).max(0)));
    let unseen_px = (marker_px - seen_px).max(0.0);
    (unseen_px.min(reach_px) - f64::from(margin))
        .max(0.0)
        .ceil() as i32
}

/// |θ(masked centres) − θ(centres with the washed-out samples unmasked)| (deg) by `method`
/// (Hyper for the geometric fit), 0 when nothing was washed out; infinite when either fit
/// fails.
fn washed_sensitivity_deg(
    pts: &[Point2<f64>],
    raw: &[Point2<f64>],
    method: Method,
    settings: &ArcSettings,
) -> f64 {
    if pts == raw {
        return 0.0;
    }
    let theta = |p: &[Point2<f64>]| -> Option<f64> {
        let c = crate::fit::fit_circle(
            if method == Method::Geometric {
                Method::Hyper
            } else {
                method
            },
            p,
        )
        .ok()?;
        Some((settings.joint_length_mm * c.curvature_per_mm()).to_degrees())
    };
    match (theta(pts), theta(raw)) {
        (Some(a), Some(b)) => (a - b).abs(),
        _ => f64::INFINITY,
    }
}

/// True when frame pixel (x, y) lies within [`EDGE_FRINGE_PX`] of a grid line of the pattern
/// (mapped through the calibration and the pattern's pose) and the squares on either side of
/// that line, a quarter square away, still show the pattern's light/dark contrast: a visible
/// edge of the pattern, where demosaicing and lateral chromatic aberration put colour
/// fringes — not the module, which hides the pattern around its marker.
fn on_pattern_edge(board: &BoardMap, frame: &Frame, x: f64, y: f64) -> bool {
    let Some(q) = board.pixel_to_plane_mm(Point2::new(x, y), 0.0) else {
        return false;
    };
    let s = board.square_mm;
    let near = EDGE_FRINGE_PX / (board.px_per_mm * s);
    let (w, h) = (frame.width() as i64, frame.height() as i64);
    let bgr = frame.bgr();
    let luma = |p: Point2<f64>| -> Option<f64> {
        let px = board.plane_to_pixel(p, 0.0)?;
        let (cx, cy) = (px.x.round() as i64, px.y.round() as i64);
        if cx < 1 || cy < 1 || cx + 1 >= w || cy + 1 >= h {
            return None;
        }
        let mut acc = 0.0;
        for yy in cy - 1..=cy + 1 {
            for xx in cx - 1..=cx + 1 {
                let i = ((yy * w + xx) * 3) as usize;
                acc +=
                    0.114 * bgr[i] as f64 + 0.587 * bgr[i + 1] as f64 + 0.299 * bgr[i + 2] as f64;
            }
        }
        Some(acc / 9.0)
    };
    let shows_pattern = |a: Point2<f64>, b: Point2<f64>| match (luma(a), luma(b)) {
        (Some(la), Some(lb)) => (la - lb).abs() > 0.5 * board.contrast,
        _ => false,
    };
    let (u, v) = (q.x / s, q.y / s);
    if (u - u.round()).abs() < near {
        let x0 = u.round() * s;
        if shows_pattern(
            Point2::new(x0 - 0.25 * s, q.y),
            Point2::new(x0 + 0.25 * s, q.y),
        ) {
            return true;
        }
    }
    if (v - v.round()).abs() < near {
        let y0 = v.round() * s;
        if shows_pattern(
            Point2::new(q.x, y0 - 0.25 * s),
            Point2::new(q.x, y0 + 0.25 * s),
        ) {
            return true;
        }
    }
    false
}

/// `JointResult::fit` of a marker fitted alone.
pub const FIT_SINGLE: &str = "single";
/// `JointResult::fit` of a marker fitted on its module's chain.
pub const FIT_CHAIN: &str = "chain";
/// Standard uncertainty of a marker's middle along its arc from its two extracted ends (px):
/// each end is the half-ink crossing interpolated between profile stations.
const ALONG_SIGMA_PX: f64 = 0.5;
/// A chain fit is kept when every marker's points fit their chain circle within this factor of
/// their own circle's RMS (plus `CHAIN_RMSE_SLACK_PX`): a chain that does not match the rig's
/// geometry (vertebra length, markers not centred on their joints) fits visibly worse.
const CHAIN_RMSE_FACTOR: f64 = 1.3;
const CHAIN_RMSE_SLACK_PX: f64 = 0.05;
/// … and every marker's middle lies within this of its place on the chain (px).
const CHAIN_MAX_ALONG_PX: f64 = 4.0;
/// … and the fitted vertebra length is within this fraction of rig.toml's: farther off, the
/// rig description (or the markers' placement) does not match the module.
const CHAIN_MAX_GAP_DEVIATION: f64 = 0.2;

/// Refits every run of adjacent healthy joints (fitted, arc length as expected, points on
/// their circle) as one chain ([`fit_chain`]) and replaces their arcs when the chain fits.
/// A joint failed only because its own angle is too uncertain is healthy: those are the
/// short markers the chain is for; if the chain is rejected it keeps its own failed fit.
fn refine_chains(
    setup: &Setup,
    fitted: &[Option<MarkerTrace>],
    extra_sigma: &[f64],
    out: &mut [JointResult],
) {
    let px = setup.board.px_per_mm;
    let joints = &setup.rig.joints;
    let healthy: Vec<bool> = (0..joints.len())
        .map(|k| {
            let a = &out[k].arc;
            let frac = a.arc_length_mm / joints[k].marker_length_mm;
            let limits = ArcSettings::new(joints[k].marker_length_mm);
            fitted[k].is_some()
                && a.circle.is_some()
                && a.fit_rmse_mm <= MAX_FIT_RMSE_PX / px
                && (limits.short_warning..=limits.long_warning).contains(&frac)
        })
        .collect();
    let healthy = |k: usize| healthy[k];
    let mut k = 0;
    while k < joints.len() {
        if !healthy(k) {
            k += 1;
            continue;
        }
        let mut e = k;
        while e + 1 < joints.len() && healthy(e + 1) {
            e += 1;
        }
        if e > k {
            refine_run(setup, fitted, extra_sigma, out, k, e);
        }
        k = e + 1;
    }
}

/// Why `fit` does not describe joints `first..=last` of `out` (their own fits in `out`), or
/// `None` when it does.
fn chain_misfit(
    fit: &ChainFit,
    out: &[JointResult],
    first: usize,
    last: usize,
    px_per_mm: f64,
) -> Option<String> {
    for (i, k) in (first..=last).enumerate() {
        let own = out[k].arc.fit_rmse_mm;
        let limit = CHAIN_RMSE_FACTOR * own + CHAIN_RMSE_SLACK_PX / px_per_mm;
        let rms = fit.rms_mm[i];
        if rms.is_nan() || limit.is_nan() || rms > limit {
            return Some(format!(
                "joint {}: chain fit RMS {:.4} mm > {:.4} mm",
                k + 1,
                fit.rms_mm[i],
                limit
            ));
        }
        let (along, max_along) = (fit.along_offset_mm[i].abs(), CHAIN_MAX_ALONG_PX / px_per_mm);
        if along.is_nan() || max_along.is_nan() || along > max_along {
            return Some(format!(
                "joint {}: marker middle {:+.3} mm from its place on the chain",
                k + 1,
                fit.along_offset_mm[i]
            ));
        }
        if !fit.kappa_sigma_per_mm[i].is_finite() {
            return Some(format!(
                "joint {}: the chain does not determine its curvature",
                k + 1
            ));
        }
    }
    None
}

fn refine_run(
    setup: &Setup,
    fitted: &[Option<MarkerTrace>],
    extra_sigma: &[f64],
    out: &mut [JointResult],
    first: usize,
    last: usize,
) {
    let px = setup.board.px_per_mm;
    let joints = &setup.rig.joints;
    let markers: Vec<ChainMarker> = (first..=last)
        .filter_map(|k| {
            let (pts, ends) = fitted[k].as_ref()?;
            Some(ChainMarker {
                points: pts,
                ends: *ends,
                length_mm: joints[k].length_mm,
                marker_length_mm: joints[k].marker_length_mm,
                start: out[k].arc.circle?,
            })
        })
        .collect();
    // One vertebra length for the module, fitted per frame from rig.toml's as the start: a
    // fixed length 0.1 mm off moves 3 mm joints' angles by ≈ 0.9° RMS (4.9 or 5.1 mm for the
    // rendered 5 mm, moderate 3 × 3 mm set), which the checks below do not catch.
    let g = setup.rig.module.vertebra_length_mm;
    let cs = ChainSettings {
        vertebra_length_mm: g,
        along_sigma_mm: ALONG_SIGMA_PX / px,
        free_gap: true,
    };
    let label = format!("joints {}–{}", first + 1, last + 1);
    let reject = |out: &mut [JointResult], why: String| {
        let note = format!(
            "{label}: vertebra chain rejected ({why}; check [module] vertebra_length_mm \
             and that the markers are centred on their joints, or pass \
             --independent-joints); fitted alone"
        );
        for j in &mut out[first..=last] {
            j.arc.warn(&note);
        }
    };
    let fit = match fit_chain(&markers, &cs) {
        Ok(f) => f,
        Err(e) => return reject(out, e.to_string()),
    };
    if let Some(why) = chain_misfit(&fit, out, first, last, px) {
        return reject(
            out,
            format!("{why}; fitted vertebra length {:.2} mm", fit.gap_mm),
        );
    }
    let (gap_dev, max_gap_dev) = ((fit.gap_mm - g).abs(), CHAIN_MAX_GAP_DEVIATION * g);
    if gap_dev.is_nan() || max_gap_dev.is_nan() || gap_dev > max_gap_dev {
        return reject(
            out,
            format!(
                "fitted vertebra length {:.2} mm vs rig.toml's {g:.2} mm",
                fit.gap_mm
            ),
        );
    }
    let nonconvergence = (!fit.converged).then(|| {
        format!(
            "chain fit did not converge ({}); best point kept",
            fit.termination
        )
    });
    for (i, k) in (first..=last).enumerate() {
        let (pts, ends) = fitted[k].as_ref().expect("healthy joints are fitted");
        let mut settings = ArcSettings::for_joint(joints[k].length_mm, joints[k].marker_length_mm);
        settings.max_rmse_mm = MAX_FIT_RMSE_PX / px;
        settings.max_bend_sigma_deg = setup.settings.max_bend_sigma_deg;
        settings.extra_sigma_deg = extra_sigma[k];
        settings.edge_bias_mm = EDGE_BIAS_PX / px;
        settings.model_error = false;
        let sigma_deg = (joints[k].length_mm * fit.kappa_sigma_per_mm[i]).to_degrees();
        out[k].arc = assess_arc(
            fit.circles[i],
            pts,
            &ends[..],
            setup.settings.method,
            &settings,
            sigma_deg,
            nonconvergence.clone(),
        );
        out[k].fit = FIT_CHAIN;
    }
}

/// `fit` of a joint whose marker reading was combined with its vertebrae's.
fn fit_with_vertebrae(fit: &str) -> &'static str {
    if fit == FIT_CHAIN {
        "chain+vertebrae"
    } else {
        "single+vertebrae"
    }
}

/// Two readings of one angle agree when they differ by at most this many σ of the difference.
const READINGS_AGREE_SIGMA: f64 = 3.0;

/// Reads every measured joint's bend from its vertebrae's outlines ([`super::vertebrae`]) and
/// combines it with the marker's (inverse-variance weights) when the two agree within
/// [`READINGS_AGREE_SIGMA`]; when they disagree the marker's reading stands and the joint is
/// flagged, naming both. A flag only for the marker's own uncertainty is lifted when the
/// combined σ is within the limit.
fn read_vertebrae(
    setup: &Setup,
    frame: &Frame,
    fitted: &[Option<MarkerTrace>],
    out: &mut [JointResult],
) {
    let module = &setup.rig.module;
    let mut read = super::vertebrae::VertebraeRead::default();
    for (k, j) in out.iter_mut().enumerate() {
        let (Some(circle), Some((_, ends))) = (j.arc.circle, fitted[k].as_ref()) else {
            continue;
        };
        if j.arc.status == ArcStatus::Failed || !j.arc.bend_deg.is_finite() {
            continue;
        }
        let coords = circle.arc_coordinates();
        let s_mid_mm = 0.5 * (coords.at_mm(&ends[0]) + coords.at_mm(&ends[1]));
        let length_mm = setup.rig.joints[k].length_mm;
        let reading = super::vertebrae::vertebrae_bend(
            &super::vertebrae::Vertebrae {
                board: &setup.board,
                frame,
                height_mm: setup.rig.pattern.marker_height_mm,
                diameter_mm: module.vertebra_diameter_mm,
                length_mm: module.vertebra_length_mm,
                square_mm: setup.rig.pattern.square_mm,
            },
            &mut read,
            &circle,
            s_mid_mm,
            length_mm,
        );
        let Ok(v) = reading else {
            continue;
        };
        if !(v.sigma_deg > 0.0 && v.sigma_deg.is_finite() && v.bend_deg.is_finite()) {
            continue;
        }
        let vert_deg = v.bend_deg;
        j.vertebrae_bend_deg = vert_deg;
        j.vertebrae_sigma_deg = v.sigma_deg;
        let (m, sm) = (j.arc.bend_deg, j.arc.bend_sigma_deg);
        let apart = (vert_deg - m).abs();
        if apart > READINGS_AGREE_SIGMA * sm.hypot(v.sigma_deg) {
            j.arc.warn(&format!(
                "the vertebrae's outlines give {vert_deg:.2}° ± {:.2}°, the marker {m:.2}° ± \
                 {sm:.2}°: they disagree (one reading is disturbed — see the overlay — or \
                 rig.toml's joint length or [module] is not this module's)",
                v.sigma_deg
            ));
            continue;
        }
        let (wm, wv) = (sm.powi(-2), v.sigma_deg.powi(-2));
        let sigma = (wm + wv).sqrt().recip();
        let combined = (m * wm + vert_deg * wv) / (wm + wv);
        j.arc.bend_deg = combined.abs();
        // A bend so small that the vertebrae turn it the other way from the marker's arc.
        j.turn_reversed = combined < 0.0;
        j.arc.bend_sigma_deg = sigma;
        j.fit = fit_with_vertebrae(j.fit);
        if sigma <= setup.settings.max_bend_sigma_deg {
            j.arc.lift(UNCERTAIN_PREFIX);
        }
    }
}
