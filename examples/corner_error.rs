//! Diagnostic: detected vs true corners on synthetic views.
use nalgebra::Point2;
use tendon_bench::camera::calibrate::auto_half_window;
use tendon_bench::camera::calibrate::min_corner_spacing_px;
use tendon_bench::camera::{projection_difference, BoardGeometry, CameraModel, Distortion};
use tendon_bench::cv;
use tendon_bench::synth::*;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let g = |i: usize, d: f64| a.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let n = g(1, 4.0) as u32;
    let blur = g(2, 0.8);
    let noise = g(3, 0.0) as f32;
    let illum = g(4, 0.0) > 0.0;
    let jpeg = g(5, 0.0) as u8;
    let seed = g(6, 3.0) as u64;
    let win = g(7, 0.0) as u32; // 0 = auto
    let count = g(8, 12.0) as usize;
    let eps = g(9, 0.001);
    let iters = g(10, 40.0) as u32;
    let k1 = g(11, -0.28);
    let layout = if g(12, 0.0) > 0.0 {
        PoseLayout::Designed
    } else {
        PoseLayout::Grid
    };
    let fr = (g(13, 0.45), g(14, 0.75));
    let tilt = (g(15, 10.0), g(16, 40.0));
    let quiet = g(17, 1.0);
    let truth = CameraModel {
        fx_px: 530.0,
        fy_px: 531.5,
        cx_px: 322.0,
        cy_px: 241.0,
        skew_px: 0.0,
        distortion: Distortion {
            k1,
            k2: if k1 == 0.0 { 0.0 } else { 0.08 },
            p1: if k1 == 0.0 { 0.0 } else { 0.001 },
            p2: if k1 == 0.0 { 0.0 } else { -0.0005 },
            k3: 0.0,
            ..Default::default()
        },
        width_px: 640,
        height_px: 480,
    };
    let board = BoardGeometry::new(9, 6, 25.0).unwrap();
    let mut cb = Checkerboard::new(board);
    cb.margin_mm = quiet * board.square_mm;
    let opts = ViewSetOptions {
        count,
        layout,
        board_fraction: fr,
        tilt_deg: tilt,
        render: RenderOptions { supersampling: n },
        photometric: Photometric {
            illumination: if illum {
                Illumination {
                    gradient: 0.25,
                    direction_deg: 30.0,
                    vignetting: 0.2,
                    ..Default::default()
                }
            } else {
                Illumination::default()
            },
            blur_sigma_px: blur,
            noise_sigma_levels: noise,
            jpeg_quality: (jpeg > 0).then_some(jpeg),
            seed: 11,
            ..Default::default()
        },
        seed,
        ..Default::default()
    };
    let t = std::time::Instant::now();
    let views = calibration_views(&truth, &cb, &opts).unwrap();
    eprintln!("render {:.2}s", t.elapsed().as_secs_f64());
    let mut all_sb = Vec::new();
    let mut all_sp = Vec::new();
    let mut all_gr = Vec::new();
    let mut objs = Vec::new();
    let mut tr = Vec::new();
    for (k, v) in views.iter().enumerate() {
        let sb = cv::find_chessboard_corners_sb(&v.image, (9, 6), false, false).unwrap();
        let Some(mut sb) = sb else {
            println!("view {k}: no board");
            continue;
        };
        if (sb[0] - v.corners_px[0]).norm() > (sb[sb.len() - 1] - v.corners_px[0]).norm() {
            sb.reverse();
        }
        let sp = min_corner_spacing_px(&sb, 9, 6).unwrap();
        let h = if win > 0 {
            win
        } else if std::env::var("NOCAP").is_ok() {
            ((sp / 4.0 - 0.5).floor() as u32).max(2)
        } else {
            auto_half_window(sp)
        };
        let sp = cv::corner_sub_pix(&v.image, &sb, h, iters, eps).unwrap();
        let stat = |c: &[Point2<f64>]| {
            let d: Vec<_> = c.iter().zip(&v.corners_px).map(|(a, b)| a - b).collect();
            let m = d.iter().fold(nalgebra::Vector2::zeros(), |s, x| s + x) / d.len() as f64;
            let rms = (d.iter().map(|x| x.norm_squared()).sum::<f64>() / d.len() as f64).sqrt();
            let max = d.iter().map(|x| x.norm()).fold(0.0, f64::max);
            (m, rms, max)
        };
        let hs: f64 = std::env::var("HS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(1.0);
        let gr = tendon_bench::camera::subpix::refine_corners(
            &v.image,
            &sb,
            ((h as f64) * hs).round() as u32,
            tendon_bench::camera::subpix::RefineCriteria {
                max_iter: 40,
                eps_px: 1e-4,
            },
        );
        let (m3, r3, x3) = stat(&gr);
        let (m1, r1, x1) = stat(&sb);
        let (m2, r2, x2) = stat(&sp);
        let c0 = v
            .corners_px
            .iter()
            .fold((f64::MAX, f64::MAX, 0.0f64, 0.0f64), |a, p| {
                (a.0.min(p.x), a.1.min(p.y), a.2.max(p.x), a.3.max(p.y))
            });
        println!(
            "view {k:2} h {h} box ({:.0},{:.0})-({:.0},{:.0}):",
            c0.0, c0.1, c0.2, c0.3
        );
        println!("   SB mean ({:+.3},{:+.3}) rms {r1:.3} max {x1:.3} | subpix mean ({:+.3},{:+.3}) rms {r2:.3} max {x2:.3} | grid ({:+.3},{:+.3}) rms {r3:.3} max {x3:.3}", m1.x, m1.y, m2.x, m2.y, m3.x, m3.y);
        all_sb.push(sb);
        all_sp.push(sp);
        all_gr.push(gr);
        objs.push(board.object_points_mm());
        tr.push(v.corners_px.clone());
    }
    use rand::SeedableRng;
    use rand_distr::Distribution;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let noisy = |s: f64, rng: &mut rand_chacha::ChaCha8Rng| -> Vec<Vec<Point2<f64>>> {
        let nd = rand_distr::Normal::new(0.0, s).unwrap();
        tr.iter()
            .map(|v| {
                v.iter()
                    .map(|p| Point2::new(p.x + nd.sample(rng), p.y + nd.sample(rng)))
                    .collect()
            })
            .collect()
    };
    let t03 = noisy(0.03, &mut rng);
    let t05 = noisy(0.05, &mut rng);
    let t05b = noisy(0.05, &mut rng);
    for (name, pts) in [
        ("truth", &tr),
        ("tr+.03", &t03),
        ("tr+.05", &t05),
        ("tr+.05b", &t05b),
        ("SB", &all_sb),
        ("subpix", &all_sp),
        ("grid", &all_gr),
    ] {
        let c =
            cv::calibrate_camera(&objs, pts, (640, 480), cv::CalibFlags::default(), None).unwrap();
        let d = projection_difference(&truth, &c.camera, 32, 24, true).unwrap();
        let k = &c.camera;
        println!("{name:7}: rms {:.4} fx {:.3} fy {:.3} cx {:.3} cy {:.3} projdiff rms {:.4} max {:.4} at {:?}",
            c.rms_px, k.fx_px, k.fy_px, k.cx_px, k.cy_px, d.rms_px, d.max_px, d.max_at_px);
    }
}
