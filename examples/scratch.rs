use tendon_bench::kinematics::*;
use tendon_bench::kinematics::pose_error::*;
use tendon_bench::kinematics::rotation::*;
use nalgebra::Vector3;
fn main() {
    let r = Robot::bundled();
    let b = Ellipsoid::bundled();
    for m in TABLE_3_4.iter() {
        let q = r.q_from_display(&m.q_display).unwrap();
        let p = r.fk(&q);
        let ev = Vector3::from(m.evaluated_mm);
        let d = p.position_mm - ev;
        let zyx = zyx_from_matrix(&p.rotation);
        let des = matrix_from_zyx(m.desired_zyx_rad);
        let n = b.outward_normal(&Vector3::from(m.desired_mm));
        println!("{} fk {:.3?} diff {:.3} |{:.3}| zyx {:.2?} evzyx {:.2?}", m.name, p.position_mm.as_slice(), d.transpose(), d.norm(), zyx, m.evaluated_zyx_rad);
        println!("   desired R cols x·n {:.3} y·n {:.3} z·n {:.3}; fk x·n {:.3}", des.column(0).dot(&n), des.column(1).dot(&n), des.column(2).dot(&n), p.tool_axis().dot(&n));
    }
    let q0 = r.q_from_display(&motions::INITIAL_Q_DISPLAY).unwrap();
    let p0 = r.fk(&q0);
    println!("initial {:?} zyx {:.3?}", p0.position_mm.as_slice(), zyx_from_matrix(&p0.rotation));
    let z = vec![0.0; 6];
    for row in table_3_2(&r, &z, TABLE_3_2_DELTAS_MM).unwrap() { println!("{} {:.4} {:.4} {:?}", row.label, row.error.position_error_mm, row.error.orientation_error_deg, row.error.orientation_error_zyz_deg); }
    let c = pose_error(&r, &z, &combined_tolerances(&r, TABLE_3_2_DELTAS_MM)).unwrap();
    println!("combined {:?}", c);
    let s = ik::IkSettings::default();
    let starts = ik::default_starts(&r);
    for m in TABLE_3_4.iter() {
        let g = IkGoal::on_wall(&b, Vector3::from(m.desired_mm)).unwrap();
        let t = std::time::Instant::now();
        let sol = solve(&r, &g, &q0, &s).unwrap();
        let ms = solve_multistart(&r, &g, &starts, &s).unwrap();
        println!("{} single {:?} q {:.2?} | multi start {} it {} conv {} {:?}", m.name, sol.report, r.q_to_display(&sol.q), ms.start, ms.total_iterations, ms.solution.report.converged, t.elapsed());
    }
    let t = std::time::Instant::now();
    let g = grid::wall_grid(&r, &b, 25, 24, &s, &starts).unwrap();
    let sm = grid::summarise(&g);
    println!("grid time {:?}", t.elapsed()); println!("grid {:?}", sm);
    let mut byel = std::collections::BTreeMap::new();
    for p in &g { let e = byel.entry((p.wall.elevation_deg*10.0) as i64).or_insert((0,0)); e.1 += 1; if p.reachable { e.0 += 1; } }
    println!("{:?}", byel);
    let mut hist = std::collections::BTreeMap::new();
    for p in &g { *hist.entry((p.start, p.reachable)).or_insert(0) += 1; }
    println!("{:?}", hist);
    let mut v: Vec<_> = g.iter().filter(|p| p.reachable).collect(); v.sort_by(|a,b| a.manipulability.task_yoshikawa.partial_cmp(&b.manipulability.task_yoshikawa).unwrap());
    for p in v.iter().take(3) { println!("minw {:?} {:?} q {:.3?} az {} el {}", p.manipulability.yoshikawa, p.manipulability.det_j, r.q_to_display(&p.q), p.wall.azimuth_deg, p.wall.elevation_deg); }
    for p in v.iter().rev().take(2) { println!("maxw {:e} q {:.3?}", p.manipulability.task_yoshikawa.unwrap(), r.q_to_display(&p.q)); }
}
pub fn extra() {}
