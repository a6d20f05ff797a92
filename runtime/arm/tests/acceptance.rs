//! Issue 8's acceptance criteria, checked through the public API against values computed
//! independently in this file (the torque formula is re-derived here, not taken from the
//! crate).

use ccl_arm::kinematics::{forward, gravity_torques, inverse};
use ccl_arm::planner::{linear_path, path_cost, step_length};
use ccl_arm::{ArmModel, Payload, PlanMethod, Planner};
use nalgebra::{Vector3, Vector4};

/// Gravity torques of the nominal arm carrying a truss, written out from the issue's
/// definition: g times mass times horizontal distance from the joint, summed over the links
/// beyond the joint (COM at midpoints) and the 0.08 kg payload at the tip.
fn truss_torques_by_definition(q: &Vector4<f64>) -> [f64; 3] {
    let (p1, p2, p3) = (q[1], q[1] + q[2], q[1] + q[2] + q[3]);
    let c = |deg: f64| deg.to_radians().cos();
    // Horizontal positions along the reach, from the shoulder.
    let elbow = 0.10 * c(p1);
    let wrist = elbow + 0.10 * c(p2);
    let tip = wrist + 0.06 * c(p3);
    let masses = [(0.15, 0.05 * c(p1)), (0.15, elbow + 0.05 * c(p2)), (0.08, wrist + 0.03 * c(p3)), (0.08, tip)];
    let about = |joint_x: f64, first: usize| -> f64 {
        9.81 * masses[first..].iter().map(|(m, x)| m * (x - joint_x)).sum::<f64>()
    };
    [about(0.0, 0), about(elbow, 1), about(wrist, 2)]
}

fn density(q: &Vector4<f64>) -> f64 {
    truss_torques_by_definition(q).iter().map(|t| t * t).sum()
}

/// Cost of a path by the midpoint rule on 100 sub-steps per segment.
fn cost_by_midpoints(path: &[Vector4<f64>]) -> f64 {
    let mut total = 0.0;
    for w in path.windows(2) {
        let len = (w[1] - w[0]).amax();
        for k in 0..100 {
            let u = (k as f64 + 0.5) / 100.0;
            total += density(&(w[0] + (w[1] - w[0]) * u)) * len / 100.0;
        }
    }
    total
}

#[test]
fn acceptance_move_with_a_truss() {
    let from = Vector4::new(0.0, 60.0, -120.0, -30.0);
    let to = Vector4::new(60.0, 20.0, -40.0, -70.0);
    let plan = Planner::default().plan(&from, &to, Payload::Truss).unwrap();
    assert_eq!(plan.method, PlanMethod::Searched);
    // Endpoints exact, steps at most 2 degrees per joint.
    assert_eq!(plan.path.first(), Some(&from));
    assert_eq!(plan.path.last(), Some(&to));
    for w in plan.path.windows(2) {
        for j in 0..4 {
            assert!((w[1][j] - w[0][j]).abs() <= 2.0 + 1e-9, "{} -> {}", w[0], w[1]);
        }
    }
    // The torque limit holds at every waypoint and densely along every segment.
    let model = ArmModel::default();
    for w in plan.path.windows(2) {
        for k in 0..=20 {
            let q = w[0] + (w[1] - w[0]) * (k as f64 / 20.0);
            model.check_joints(&q).unwrap();
            for t in truss_torques_by_definition(&q) {
                assert!(t.abs() <= 0.6, "{t} N m at {q}");
            }
        }
    }
    assert!(plan.max_torque <= 0.6);
    // The straight path's cost by independent integration: the elbow moves 80 degrees, the
    // longest change, so ds = 80 du over u in 0..1.
    let mut linear = 0.0;
    for k in 0..8000 {
        let u = (k as f64 + 0.5) / 8000.0;
        linear += density(&(from + (to - from) * u)) * 80.0 / 8000.0;
    }
    assert!((plan.linear_cost - linear).abs() < 1e-6 * linear, "{} vs {linear}", plan.linear_cost);
    // The planned cost, also re-integrated independently, is below the straight path's.
    let planned = cost_by_midpoints(&plan.path);
    assert!((plan.cost - planned).abs() < 1e-6 * planned, "{} vs {planned}", plan.cost);
    assert!(planned < linear, "planned {planned} >= straight {linear}");
    // Not just marginally: the search finds a path at least 20% cheaper.
    assert!(planned < 0.8 * linear, "planned {planned} vs straight {linear}");
}

#[test]
fn crate_cost_matches_independent_integration_on_any_path() {
    let path = vec![
        Vector4::new(0.0, 10.0, -20.0, 30.0),
        Vector4::new(2.0, 11.0, -22.0, 29.0),
        Vector4::new(3.0, 13.0, -22.5, 27.0),
    ];
    let ours = path_cost(&ArmModel::default(), &path, Payload::Truss);
    let theirs = cost_by_midpoints(&path);
    assert!((ours - theirs).abs() < 1e-7 * theirs, "{ours} vs {theirs}");
}

#[test]
fn ik_of_fk_round_trips_over_a_grid() {
    // Every in-range configuration with q3 <= 0 (the elbow-up branch) on a 15-degree grid:
    // IK of its tip with its own gripper pitch must give the configuration back. Where the
    // reach is negative or the yaw is ambiguous (tip on the axis) only the tip is compared.
    let m = ArmModel::default();
    let mut exact = 0;
    let mut total = 0;
    let range = |lo: i32, hi: i32| (lo..=hi).step_by(15).map(f64::from);
    for q1 in range(-90, 90) {
        for q2 in range(-90, 90) {
            for q3 in range(-150, 0) {
                for q4 in range(-90, 90) {
                    let q = Vector4::new(q1, q2, q3, q4);
                    let tip = forward(&m, &q);
                    let pitch = q2 + q3 + q4;
                    total += 1;
                    let back =
                        inverse(&m, &tip, pitch).unwrap_or_else(|e| panic!("IK failed for FK({q}) = {tip}: {e}"));
                    assert!((forward(&m, &back) - tip).norm() < 1e-8, "{q} -> {back}");
                    let on_axis = tip.x.hypot(tip.y) < 1e-9;
                    let wrapped = |a: f64| (a + 540.0).rem_euclid(360.0) - 180.0;
                    if !on_axis && (back - q).amax() > 1e-5 {
                        // Same pose through the other yaw: the reach changed sign.
                        assert!((wrapped(back[0] - q[0]).abs() - 180.0).abs() < 1e-6, "{q} -> {back}");
                    } else if !on_axis {
                        exact += 1;
                    }
                }
            }
        }
    }
    // Most of the grid is recovered exactly (negative reach is the exception).
    assert!(exact * 10 > total * 8, "{exact} of {total}");
}

#[test]
fn fk_of_ik_is_the_target_over_a_box() {
    let m = ArmModel::default();
    let mut solved = 0;
    for i in 0..=10 {
        for j in 0..=10 {
            for k in 0..=6 {
                let p = Vector3::new(0.02 * i as f64 - 0.02, 0.04 * j as f64 - 0.2, 0.04 * k as f64 - 0.1);
                for pitch in [-90.0, -45.0, 0.0] {
                    if let Ok(q) = inverse(&m, &p, pitch) {
                        m.check_joints(&q).unwrap();
                        assert!(q[2] <= 0.0, "elbow-up");
                        assert!((forward(&m, &q) - p).norm() < 1e-9, "{p} -> {q}");
                        solved += 1;
                    }
                }
            }
        }
    }
    assert!(solved > 300, "only {solved} targets solved");
}

#[test]
fn straight_path_of_the_crate_is_straight() {
    let from = Vector4::new(0.0, 60.0, -120.0, -30.0);
    let to = Vector4::new(60.0, 20.0, -40.0, -70.0);
    let p = linear_path(&from, &to, 2.0);
    let total: f64 = p.windows(2).map(|w| step_length(&w[0], &w[1])).sum();
    assert!((total - 80.0).abs() < 1e-9);
    let t = gravity_torques(&ArmModel::default(), &to, Payload::Truss);
    let by_def = truss_torques_by_definition(&to);
    for k in 0..3 {
        assert!((t[k + 1] - by_def[k]).abs() < 1e-12);
    }
}
