//! The mechanics figures: Tables 2.8, 3.5, 3.6 and the virtual-work Cases 1–8 (Section 3.4.3,
//! Fig 3.14: the text's statements, checked one by one; each note says what was checked).

use super::{Published, Row, Status};
use crate::mechanics::expfit::fit_two_term_exponential;
use crate::mechanics::virtual_work::VwOptions;
use crate::mechanics::{
    Coupling, Friction, Loads, MechanicsError, ModuleGeometry, QuasiStatic, QuasiStaticOptions,
    TendonArm, VirtualWork, VwSolver,
};
use std::f64::consts::FRAC_PI_2;

type Result<T> = std::result::Result<T, MechanicsError>;

/// Relative tolerance for Table 2.8 (the acceptance: 0.5 %).
const TABLE_2_8_REL_TOL: f64 = 0.005;
/// Table 3.6 tolerance: 0.15° max over rows 2–10 (the acceptance).
const TABLE_3_6_TOL_DEG: f64 = 0.15;
/// Table 3.5's a is printed to two significant figures (17 ± 0.5, i.e. ±3 %).
const TABLE_3_5_RATIO_REL_TOL: f64 = 0.03;
/// Modulus stated for Section 3.4.3's studies and Table 3.6.
pub const STATED_MU: f64 = 0.91;

/// Table 3.6's tensions: linspace(0.1, 15, 10) N, printed rounded to two decimals.
pub fn table_3_6_tensions() -> Vec<f64> {
    (0..10)
        .map(|i| 0.1 + (15.0 - 0.1) * i as f64 / 9.0)
        .collect()
}

/// Table 3.6 as printed: bend angle (°) for μ_R = 0, 0.25, 0.5, 1.
pub const TABLE_3_6: [[f64; 4]; 10] = [
    [0.0470, 0.0468, 0.0467, 0.0465],
    [1.7234, 1.7232, 1.7231, 1.7229],
    [3.6393, 3.6391, 3.6389, 3.6387],
    [5.8644, 5.8642, 5.8640, 5.8637],
    [8.5032, 8.5030, 8.5027, 8.5025],
    [11.7217, 11.7214, 11.7212, 11.7209],
    [15.8055, 15.8051, 15.8048, 15.8044],
    [21.3047, 21.3043, 21.3039, 21.3034],
    [29.4668, 29.4661, 29.4656, 29.4649],
    [43.7495, 43.7485, 43.7476, 43.7464],
];
/// μ_R of Table 3.6's columns.
pub const TABLE_3_6_MU_R: [f64; 4] = [0.0, 0.25, 0.5, 1.0];

/// All mechanics comparison rows, in the order of the dissertation.
pub fn mechanics_rows() -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    table_2_8(&mut rows)?;
    table_3_5(&mut rows)?;
    table_3_6(&mut rows)?;
    case_1(&mut rows)?;
    cases_2_and_3(&mut rows)?;
    cases_4_to_7(&mut rows)?;
    case_8(&mut rows)?;
    Ok(rows)
}

fn row(source: &str, quantity: String, paper: Published, computed: Option<f64>) -> Row {
    Row {
        source: source.into(),
        quantity,
        paper,
        computed,
        computed_as_stated: None,
        status: Status::Differs,
        note: String::new(),
        decimals: 4,
    }
}

fn qs(geometry: ModuleGeometry, mu: f64, options: QuasiStaticOptions) -> Result<QuasiStatic> {
    QuasiStatic::new(geometry, mu, Loads::default(), options)
}

fn table_2_8(rows: &mut Vec<Row>) -> Result<()> {
    let readings = [
        (
            "Eq 3.21b (2L·I), arm r_T cos θ + l₂ sin θ",
            QuasiStaticOptions::default(),
        ),
        (
            "Eq 3.21a without L (2(r_c+t)·I), arm r_T",
            QuasiStaticOptions::eq_3_21a(),
        ),
    ];
    for (mu, paper) in [(0.22, 11.38), (2.0, 103.5)] {
        for (name, opts) in readings {
            let t = qs(ModuleGeometry::nominal(3.0), mu, opts)?.tension_n(FRAC_PI_2)?;
            let ok = (t / paper - 1.0).abs() <= TABLE_2_8_REL_TOL;
            let mut r = row(
                "Table 2.8",
                format!("as designed, μ = {mu}, T at 90° (N)"),
                Published::Num(paper),
                Some(t),
            );
            r.status = if ok {
                Status::Reproduced
            } else {
                Status::Differs
            };
            r.note = format!("{name}; within {:.1} %", 100.0 * TABLE_2_8_REL_TOL);
            r.decimals = 3;
            rows.push(r);
        }
    }
    let optimum = ModuleGeometry {
        l1_mm: 1.55,
        l2_mm: 7.11,
        vertebra_length_mm: 4.0,
        vertebra_diameter_mm: 3.0,
        tube_outer_diameter_mm: 3.20,
        tendon_offset_mm: 1.30,
    };
    for (mu, paper) in [(0.22, 2.49), (2.0, 22.61)] {
        for (name, opts) in readings {
            let t = qs(optimum, mu, opts)?.tension_n(FRAC_PI_2)?;
            let mut r = row(
                "Table 2.8",
                format!("optimised, μ = {mu}, T at 90° (N)"),
                Published::Num(paper),
                Some(t),
            );
            r.status = Status::NotReproducible;
            r.note = format!(
                "{name}; the optimum (r_T 1.30, D 3.20, l₁ 1.55, l₂ 7.11) gives this, not the \
                 printed value; the section contradicts itself (bound l₁ ≥ 2.5 vs 1.55, identical \
                 optima for both μ)"
            );
            r.decimals = 3;
            rows.push(r);
        }
    }
    Ok(())
}

/// Table 3.5 as printed: (label, L mm, μ, a, b, c, d).
const TABLE_3_5: [(&str, f64, f64, [f64; 4]); 7] = [
    ("L = 3 mm", 3.0, 0.91, [17.0, 0.10, -17.0, -11.0]),
    ("L = 6 mm", 6.0, 0.91, [16.0, 0.10, -16.0, -13.0]),
    ("L = 9 mm", 9.0, 0.91, [13.0, 0.10, -13.0, -15.0]),
    ("L = 12 mm", 12.0, 0.91, [11.0, 0.10, -11.0, -17.0]),
    ("μ = 0.45", 3.0, 0.45, [8.60, 0.10, -8.60, -11.0]),
    ("μ = 0.91", 3.0, 0.91, [17.0, 0.10, -17.0, -11.0]),
    ("μ = 1.82", 3.0, 1.82, [35.0, 0.10, -35.0, -11.0]),
];

fn table_3_5(rows: &mut Vec<Row>) -> Result<()> {
    // "data points at 5° increments" over the studied range 0–36°.
    let theta: Vec<f64> = (0..=7).map(|k| (5.0 * k as f64).to_radians()).collect();
    let mut a_by_mu = Vec::new();
    for (label, l, mu, printed) in TABLE_3_5 {
        let m = qs(
            ModuleGeometry::nominal(l),
            mu,
            QuasiStaticOptions::default(),
        )?;
        let t: Vec<f64> = theta
            .iter()
            .map(|&x| m.tension_n(x))
            .collect::<Result<_>>()?;
        let fit = fit_two_term_exponential(&theta, &t)?;
        let got = [fit.a, fit.b, fit.c, fit.d];
        for (k, name) in ["a (N)", "b (1/rad)", "c (N)", "d (1/rad)"]
            .iter()
            .enumerate()
        {
            let mut r = row(
                "Table 3.5",
                format!("{label}: {name}"),
                Published::Num(printed[k]),
                Some(got[k]),
            );
            r.note = format!(
                "fit of the quasi-static curve at 0–35° in 5° steps, θ in rad (R² = {:.6}); \
                 no model tried reproduces the printed plateau",
                fit.r_squared
            );
            r.decimals = 3;
            rows.push(r);
        }
        let at35 = 35f64.to_radians();
        let printed_t =
            printed[0] * (printed[1] * at35).exp() + printed[2] * (printed[3] * at35).exp();
        let mut r = row(
            "Table 3.5",
            format!("{label}: T at 35° (N)"),
            Published::Num(printed_t),
            Some(m.tension_n(at35)?),
        );
        r.note = "paper value evaluated from the printed coefficients (θ in rad)".into();
        r.decimals = 3;
        rows.push(r);
        if l == 3.0 {
            a_by_mu.push((mu, printed[0], fit.a));
        }
    }
    let (_, a_ref_paper, a_ref_fit) = a_by_mu
        .iter()
        .copied()
        .find(|x| x.0 == STATED_MU)
        .unwrap_or((1.0, 1.0, 1.0));
    for (mu, a_paper, a_fit) in a_by_mu.into_iter().filter(|x| x.0 != STATED_MU) {
        let paper = a_paper / a_ref_paper;
        let computed = a_fit / a_ref_fit;
        let mut r = row(
            "Table 3.5",
            format!("a(μ = {mu}) / a(μ = 0.91)"),
            Published::Num(paper),
            Some(computed),
        );
        let ok = (computed / paper - 1.0).abs() <= TABLE_3_5_RATIO_REL_TOL;
        r.status = if ok {
            Status::Reproduced
        } else {
            Status::Differs
        };
        r.note = format!(
            "the model's T ∝ μ makes a ∝ μ; a is printed to 2 significant figures (tolerance {:.0} %)",
            100.0 * TABLE_3_5_RATIO_REL_TOL
        );
        rows.push(r);
    }
    Ok(())
}

/// The single 6 mm module of Table 3.6 (l₂ = 3, r_T = 1), virtual work, one joint.
fn table_3_6_model(mu: f64, friction: Friction) -> Result<VirtualWork> {
    VirtualWork::uniform(
        1,
        ModuleGeometry::nominal(6.0),
        mu,
        Loads::default(),
        friction,
        VwOptions::default(),
    )
}

fn vw_angle_deg(model: &VirtualWork, tension_n: f64) -> Result<f64> {
    let s = VwSolver::default().solve(model, tension_n, None);
    if !s.report.converged {
        return Err(MechanicsError::NotConverged {
            what: "virtual-work solve",
            reason: s.report.termination,
        });
    }
    Ok(s.theta_rad[0].to_degrees())
}

/// Least-squares μ for Table 3.6's μ_R = 0 column over rows 2–10 (golden-section search on
/// the sum of squared angle errors, which is unimodal in μ here).
pub fn table_3_6_effective_mu() -> Result<f64> {
    let tensions = table_3_6_tensions();
    let sse = |mu: f64| -> Result<f64> {
        let m = table_3_6_model(mu, Friction::none())?;
        let mut s = 0.0;
        for k in 1..10 {
            s += (vw_angle_deg(&m, tensions[k])? - TABLE_3_6[k][0]).powi(2);
        }
        Ok(s)
    };
    let (mut a, mut b) = (0.2, 2.0);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (sse(c)?, sse(d)?);
    while b - a > 1e-7 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = sse(c)?;
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = sse(d)?;
        }
    }
    Ok(0.5 * (a + b))
}

fn table_3_6(rows: &mut Vec<Row>) -> Result<()> {
    let tensions = table_3_6_tensions();
    let mu = table_3_6_effective_mu()?;
    let mut r = row(
        "Table 3.6",
        "tube modulus μ (N/mm²)".into(),
        Published::Num(STATED_MU),
        Some(mu),
    );
    r.status = Status::Differs;
    r.note = "least-squares fit to the μ_R = 0 column, rows 2–10: the table needs this μ, not the \
              stated 0.91"
        .into();
    rows.push(r);

    // Friction moment magnitude M₀ = F_load·r_f identified from the μ_R > 0 columns: the angle
    // change is linear in the (tiny) friction moment, Δθ = s·M₀·sin(atan μ_R).
    let frictionless = table_3_6_model(mu, Friction::none())?;
    let probe_moment = 1e-3; // N·mm
    let w = Loads::default().vertebra_weight_n;
    let probe = table_3_6_model(
        mu,
        Friction {
            mu_r: 1.0,
            joint_friction_radius_mm: probe_moment / (w * 1f64.atan().sin()),
            ..Friction::none()
        },
    )?;
    let mut base = Vec::new();
    let mut sens = Vec::new();
    for &t in &tensions {
        let b = vw_angle_deg(&frictionless, t)?;
        sens.push((vw_angle_deg(&probe, t)? - b) / probe_moment);
        base.push(b);
    }
    let (mut num, mut den) = (0.0, 0.0);
    for k in 1..10 {
        for c in 1..4 {
            let x = sens[k] * TABLE_3_6_MU_R[c].atan().sin();
            num += x * (TABLE_3_6[k][c] - TABLE_3_6[k][0]);
            den += x * x;
        }
    }
    let m0 = num / den;
    let mut r = row(
        "Table 3.6",
        "joint friction moment scale F_load·r_f (N·mm)".into(),
        Published::Text("not given".into()),
        Some(m0),
    );
    r.status = Status::NotReproducible;
    r.decimals = 6;
    r.note = format!(
        "identified from the μ_R columns (Eq 3.27 as a constant moment); with W = 0.30 mN (29 mg) \
         it needs r_f = {:.2} mm, with 299 mg r_f = {:.2} mm; the text gives neither",
        m0 / 0.30e-3,
        m0 / (0.299e-3 * 9.81)
    );
    rows.push(r);

    let r_f = m0 / w;
    for (c, &mu_r) in TABLE_3_6_MU_R.iter().enumerate() {
        let model = table_3_6_model(
            mu,
            Friction {
                mu_r,
                joint_friction_radius_mm: r_f,
                ..Friction::none()
            },
        )?;
        let model_stated = table_3_6_model(
            STATED_MU,
            Friction {
                mu_r,
                joint_friction_radius_mm: r_f,
                ..Friction::none()
            },
        )?;
        for (k, &t) in tensions.iter().enumerate() {
            let got = vw_angle_deg(&model, t)?;
            let mut r = row(
                "Table 3.6",
                format!("μ_R = {mu_r}, T = {t:.2} N: θ (°)"),
                Published::Num(TABLE_3_6[k][c]),
                Some(got),
            );
            r.computed_as_stated = Some(vw_angle_deg(&model_stated, t)?);
            let dev = (got - TABLE_3_6[k][c]).abs();
            r.status = if k == 0 {
                Status::NotReproducible
            } else if dev <= TABLE_3_6_TOL_DEG {
                Status::ConsistentByConstruction
            } else {
                Status::Differs
            };
            r.note = if k == 0 {
                "row 1 is an outlier: it matches μ ≈ 1.0, not the μ the other rows need".into()
            } else {
                format!(
                    "μ = {mu:.4} and F_load·r_f fitted to this same table (as stated: μ = 0.91): \
                     agreement by construction, not independent evidence; tolerance \
                     {TABLE_3_6_TOL_DEG}°"
                )
            };
            if c > 0 && k > 0 {
                // The friction effect itself, Δθ from the μ_R = 0 column.
                let paper_delta = TABLE_3_6[k][c] - TABLE_3_6[k][0];
                let got_delta = got - base[k];
                r.note.push_str(&format!(
                    "; friction Δθ paper {paper_delta:+.4}°, computed {got_delta:+.4}°"
                ));
            }
            rows.push(r);
        }
    }
    Ok(())
}

fn case_1(rows: &mut Vec<Row>) -> Result<()> {
    let tensions = table_3_6_tensions();
    for l in [3.0, 6.0, 9.0] {
        let g = ModuleGeometry::nominal(l);
        let vw = VirtualWork::uniform(
            1,
            g,
            STATED_MU,
            Loads::default(),
            Friction::none(),
            VwOptions::default(),
        )?;
        // Only each model's own arm: with the QS arm also at θ/2 the two models are the same
        // equation for one frictionless joint, and their agreement would be no evidence.
        {
            let name = "QS arm at θ (Eq 3.23c), VW at θ/2 (Eq 3.25); with one arm for both the \
                        models are one equation (not compared)";
            let q = qs(
                g,
                STATED_MU,
                QuasiStaticOptions {
                    arm: TendonArm::FullAngle,
                    ..Default::default()
                },
            )?;
            let mut worst: f64 = 0.0;
            for &t in &tensions {
                let a = vw_angle_deg(&vw, t)?;
                let b = q.bend_angle_rad(t)?.to_degrees();
                worst = worst.max((a - b).abs());
            }
            let mut r = row(
                "Case 1 (Fig 3.14a)",
                format!("L = {l} mm: max |θ_VW − θ_QS| over 0.1–15 N (°)"),
                Published::Text("good agreement".into()),
                Some(worst),
            );
            r.status = if worst < 0.01 {
                Status::Reproduced
            } else {
                Status::Differs
            };
            r.note = format!("{name}; μ = 0.91, no friction");
            rows.push(r);
        }
    }
    Ok(())
}

/// Case friction of Section 3.4.3: μ_f = μ_R = 0.25 with the default tendon load and snap-pin
/// radius.
fn case_friction() -> Friction {
    Friction {
        mu_f: 0.25,
        mu_r: 0.25,
        ..Friction::default()
    }
}

/// Smallest difference (°) the text can call "observable" on Fig 3.14's axes (0–45°): Table 3.6's
/// joint-friction variations of ≤ 2·10⁻³° are called "no observable difference".
const OBSERVABLE_DEG: f64 = 0.01;

/// Converged joint angles (°) of a sweep, one vector per tension.
fn sweep_deg(model: &VirtualWork, tensions: &[f64]) -> Result<Vec<Vec<f64>>> {
    VwSolver::default()
        .sweep(model, tensions)
        .into_iter()
        .map(|s| {
            if s.report.converged {
                Ok(s.theta_rad.iter().map(|t| t.to_degrees()).collect())
            } else {
                Err(MechanicsError::NotConverged {
                    what: "virtual-work sweep",
                    reason: s.report.termination,
                })
            }
        })
        .collect()
}

fn chain(n: usize, l: f64, mu: &[f64], friction: Friction) -> Result<VirtualWork> {
    let g = ModuleGeometry::nominal(l);
    VirtualWork::new(
        (0..n)
            .map(|i| crate::mechanics::VwJoint {
                geometry: g,
                mu: mu[i.min(mu.len() - 1)],
            })
            .collect(),
        Loads::default(),
        friction,
        VwOptions {
            coupling: Coupling::Printed,
            ..Default::default()
        },
    )
}

/// Largest |a − b| over all tensions and joints (°).
fn max_abs_diff(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs()))
        .fold(0.0, f64::max)
}

fn observable_status(effect_deg: f64) -> Status {
    if effect_deg >= OBSERVABLE_DEG {
        Status::Reproduced
    } else {
        Status::Differs
    }
}

/// Case 2 (one 6 mm module, each friction alone) and Case 3 (3, 6, 9 mm with all friction).
fn cases_2_and_3(rows: &mut Vec<Row>) -> Result<()> {
    let tensions = table_3_6_tensions();
    let f = case_friction();
    let ideal = sweep_deg(&chain(1, 6.0, &[STATED_MU], Friction::none())?, &tensions)?;
    let joint_only = sweep_deg(
        &chain(1, 6.0, &[STATED_MU], Friction { mu_f: 0.0, ..f })?,
        &tensions,
    )?;
    let tendon_only = sweep_deg(
        &chain(1, 6.0, &[STATED_MU], Friction { mu_r: 0.0, ..f })?,
        &tensions,
    )?;
    let d_joint = max_abs_diff(&ideal, &joint_only);
    let mut r = row(
        "Case 2 (Fig 3.14b)",
        "L = 6 mm, joint friction only (μ_R = 0.25): max |θ − θ_ideal| over 0.1–15 N (°)".into(),
        Published::Text("no observable difference (third-decimal variations)".into()),
        Some(d_joint),
    );
    r.status = if d_joint < OBSERVABLE_DEG {
        Status::Reproduced
    } else {
        Status::Differs
    };
    r.note = format!(
        "μ = 0.91, printed coupling; 'observable' taken as ≥ {OBSERVABLE_DEG}° on Fig 3.14's axes"
    );
    r.decimals = 6;
    rows.push(r);
    let d_tendon = max_abs_diff(&ideal, &tendon_only);
    let n_load = Friction::default().tendon_normal_load_n;
    let mut r = row(
        "Case 2 (Fig 3.14b)",
        "L = 6 mm, tendon friction only (μ_f = 0.25): max |θ − θ_ideal| over 0.1–15 N (°)".into(),
        Published::Text("an observable nonlinear reduction of the bend angle".into()),
        Some(d_tendon),
    );
    r.status = observable_status(d_tendon);
    r.note = format!(
        "Eq 3.26 with the default tendon normal load N = W_T·L_T = {n_load:.2e} N: the tension \
         loss μ_f·N = {:.2e} N per channel; 'observable' taken as ≥ {OBSERVABLE_DEG}°",
        0.25 * n_load
    );
    r.decimals = 6;
    rows.push(r);

    // Case 3: with all friction, longer joints bend more, and every response is below Case 1's.
    let mut by_len = Vec::new();
    let mut worst_drop: f64 = f64::INFINITY;
    let mut largest_drop: f64 = 0.0;
    for l in [3.0, 6.0, 9.0] {
        let fr = sweep_deg(&chain(1, l, &[STATED_MU], f)?, &tensions)?;
        let id = sweep_deg(&chain(1, l, &[STATED_MU], Friction::none())?, &tensions)?;
        for (a, b) in id.iter().zip(&fr).skip(1) {
            worst_drop = worst_drop.min(a[0] - b[0]);
            largest_drop = largest_drop.max(a[0] - b[0]);
        }
        by_len.push(fr);
    }
    let (mut margin, mut at_n) = (f64::INFINITY, f64::NAN);
    for k in 1..tensions.len() {
        let m = (by_len[1][k][0] - by_len[0][k][0]).min(by_len[2][k][0] - by_len[1][k][0]);
        if m < margin {
            (margin, at_n) = (m, tensions[k]);
        }
    }
    let mut r = row(
        "Case 3 (Fig 3.14c)",
        "μ_f = μ_R = 0.25: min of θ(6 mm) − θ(3 mm), θ(9 mm) − θ(6 mm) over 1.76–15 N (°)".into(),
        Published::Text("the bend angle is larger for a longer joint".into()),
        Some(margin),
    );
    r.status = if margin > 0.0 {
        Status::Reproduced
    } else {
        Status::Differs
    };
    r.note = format!(
        "μ = 0.91, one module each; checked: the ordering by joint length at every tension \
         (least margin at {at_n:.2} N)"
    );
    r.decimals = 3;
    rows.push(r);
    let mut r = row(
        "Case 3 (Fig 3.14c)",
        "max θ_Case 1 − θ_Case 3 over L = 3, 6, 9 mm and 1.76–15 N (°)".into(),
        Published::Text("lower than Case 1 as a result of the added friction".into()),
        Some(largest_drop),
    );
    r.status = if worst_drop >= 0.0 && largest_drop >= OBSERVABLE_DEG {
        Status::Reproduced
    } else {
        Status::Differs
    };
    r.note = format!(
        "friction lowers every angle (smallest drop {worst_drop:.2e}°) but by at most this: \
         'observable' taken as ≥ {OBSERVABLE_DEG}°"
    );
    r.decimals = 6;
    rows.push(r);
    Ok(())
}

fn cases_4_to_7(rows: &mut Vec<Row>) -> Result<()> {
    let tensions = table_3_6_tensions();
    let friction = case_friction();
    let cases = [
        ("Case 4", 3.0, Friction::none()),
        ("Case 5", 3.0, friction),
        ("Case 6", 6.0, Friction::none()),
        ("Case 7", 6.0, friction),
    ];
    for (name, l, f) in cases {
        for n in [2usize, 3] {
            let m = chain(n, l, &[STATED_MU], f)?;
            let angles = sweep_deg(&m, &tensions)?;
            let mut margin = f64::INFINITY;
            for s in angles.iter().skip(1) {
                for w in s.windows(2) {
                    margin = margin.min(w[0] - w[1]);
                }
            }
            let order = if n == 2 {
                "θ₁ > θ₂"
            } else {
                "θ₁ > θ₂ > θ₃"
            };
            let mut r = row(
                &format!("{name} (Fig 3.14)"),
                format!("L = {l} mm, n = {n}: min θᵢ − θᵢ₊₁ over 1.76–15 N (°)"),
                Published::Text(order.into()),
                Some(margin),
            );
            r.status = if margin > 0.0 {
                Status::Reproduced
            } else {
                Status::Differs
            };
            r.note = if f.mu_f > 0.0 {
                let ideal = sweep_deg(&chain(n, l, &[STATED_MU], Friction::none())?, &tensions)?;
                let effect = max_abs_diff(&ideal, &angles);
                format!(
                    "checked: only the ordering, as in the frictionless case; not checked by this \
                     row: the friction statements — μ_f = μ_R = 0.25 (default tendon load, \
                     snap-pin radius) changes the angles by ≤ {effect:.1e}°; printed coupling"
                )
            } else {
                "no friction; printed coupling (Eq 3.25); checked: the ordering at every tension"
                    .into()
            };
            r.decimals = 3;
            rows.push(r);
        }
        if f.mu_f > 0.0 {
            // The friction statement itself: "the observable equal response … is absent",
            // "lower bend angle response as a result of … more losses".
            let mut effect: f64 = 0.0;
            for n in [1usize, 2, 3] {
                let a = sweep_deg(&chain(n, l, &[STATED_MU], f)?, &tensions)?;
                let b = sweep_deg(&chain(n, l, &[STATED_MU], Friction::none())?, &tensions)?;
                effect = effect.max(max_abs_diff(&a, &b));
            }
            let mut r = row(
                &format!("{name} (Fig 3.14)"),
                format!("L = {l} mm, n = 1–3: max |θ − θ_frictionless| over 0.1–15 N (°)"),
                Published::Text("friction losses lower the responses observably".into()),
                Some(effect),
            );
            r.status = observable_status(effect);
            r.note = format!(
                "μ_f = μ_R = 0.25 with the default tendon load and snap-pin radius; \
                 'observable' taken as ≥ {OBSERVABLE_DEG}°"
            );
            r.decimals = 6;
            rows.push(r);
        }
        if name == "Case 7" {
            let below: Vec<f64> = tensions.iter().copied().filter(|&t| t < 6.0).collect();
            for n in [2usize, 3] {
                let m = chain(n, l, &[STATED_MU], f)?;
                let sols = VwSolver::default().sweep(&m, &below);
                let min_deg = sols
                    .iter()
                    .flat_map(|s| s.theta_rad.iter().map(|t| t.to_degrees()))
                    .fold(f64::INFINITY, f64::min);
                let held = sols
                    .iter()
                    .zip(&below)
                    .filter(|(s, _)| !s.held_by_friction().is_empty())
                    .map(|(_, t)| format!("{t:.2}"))
                    .collect::<Vec<_>>();
                let mut r = row(
                    "Case 7 (Fig 3.14)",
                    format!("L = 6 mm, n = {n}, μ_f = μ_R = 0.25: min θᵢ below 6 N (°)"),
                    Published::Text("negative bend angles between 0 and 6 N".into()),
                    Some(min_deg),
                );
                r.status = if min_deg < 0.0 {
                    Status::Reproduced
                } else {
                    Status::NotReproducible
                };
                r.note = format!(
                    "friction resists motion and cannot drive it: below the break-away moment a \
                     joint is held at rest, so no angle is negative ({}); the text itself calls \
                     the negative angles practically impossible",
                    if held.is_empty() {
                        "here every joint breaks away at every tension of the sweep".to_string()
                    } else {
                        format!("joints held by friction at {} N", held.join(", "))
                    }
                );
                r.decimals = 6;
                rows.push(r);
            }
        }
    }
    Ok(())
}

/// Case 8: two 6 mm modules, no friction, (μ₁, μ₂) = (0.91, 0.91), (0.91, 0.5), (0.5, 0.5).
fn case_8(rows: &mut Vec<Row>) -> Result<()> {
    let tensions = table_3_6_tensions();
    let run = |mu: [f64; 2]| -> Result<Vec<Vec<f64>>> {
        sweep_deg(&chain(2, 6.0, &mu, Friction::none())?, &tensions)
    };
    let stiff = run([0.91, 0.91])?;
    let mixed = run([0.91, 0.5])?;
    let soft = run([0.5, 0.5])?;
    let spread = |a: &[Vec<f64>]| a.iter().map(|v| v[0] - v[1]).fold(0.0, f64::max);
    let distal = |a: &[Vec<f64>]| a.iter().map(|v| vec![v[1]]).collect::<Vec<_>>();
    let (s_stiff, s_mixed, s_soft) = (spread(&stiff), spread(&mixed), spread(&soft));

    let mut r = row(
        "Case 8 (Fig 3.14h)",
        "max θ₁ − θ₂ at (0.5, 0.5) minus at (0.91, 0.91) N/mm² over 0.1–15 N (°)".into(),
        Published::Text("softer tubes: a much larger base-joint than distal response".into()),
        Some(s_soft - s_stiff),
    );
    r.status = if s_soft > s_stiff {
        Status::Reproduced
    } else {
        Status::Differs
    };
    r.note = format!(
        "printed coupling, no friction; max θ₁ − θ₂: {s_soft:.2}° at (0.5, 0.5), {s_stiff:.2}° \
         at (0.91, 0.91)"
    );
    r.decimals = 3;
    rows.push(r);

    let mut r = row(
        "Case 8 (Fig 3.14h)",
        "max θ₁ − θ₂ at (0.91, 0.5) minus at (0.91, 0.91) N/mm² over 0.1–15 N (°)".into(),
        Published::Text("a softer distal tube reduces the difference between the joints".into()),
        Some(s_mixed - s_stiff),
    );
    r.status = if s_mixed < s_stiff {
        Status::Reproduced
    } else {
        Status::Differs
    };
    r.note = format!(
        "printed coupling, no friction; max θ₁ − θ₂: {s_mixed:.2}° at (0.91, 0.5), {s_stiff:.2}° \
         at (0.91, 0.91)"
    );
    r.decimals = 3;
    rows.push(r);

    let overlap = max_abs_diff(&distal(&mixed), &distal(&soft));
    let mut r = row(
        "Case 8 (Fig 3.14h)",
        "max |θ₂(0.91, 0.5) − θ₂(0.5, 0.5)| over 0.1–15 N (°)".into(),
        Published::Text("the distal joints' curves overlap (same distal tube)".into()),
        Some(overlap),
    );
    r.status = if overlap < 1e-6 {
        Status::ConsistentByConstruction
    } else {
        Status::Differs
    };
    r.note = "in Eq 3.25 as printed the distal joint balances its own tube alone, so its angle \
              cannot depend on μ₁: agreement by the equation's structure"
        .into();
    r.decimals = 6;
    rows.push(r);
    Ok(())
}
