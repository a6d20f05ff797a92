//! Measures planning time: the acceptance move (median of 21 runs) and 200 random feasible
//! motions, for the default and the fast planner options, and a cached repeat.
//!
//! `cargo run --release -p ccl-arm --example plan_timing`

use std::time::Instant;

use ccl_arm::kinematics::check_torque;
use ccl_arm::{ArmModel, Payload, PlanCache, Planner, PlannerOptions};
use nalgebra::Vector4;

fn main() -> Result<(), ccl_arm::ArmError> {
    let model = ArmModel::default();
    let from = Vector4::new(0.0, 60.0, -120.0, -30.0);
    let to = Vector4::new(60.0, 20.0, -40.0, -70.0);
    let cases = random_cases(&model, 200);
    for (name, options) in [("default", PlannerOptions::default()), ("fast", PlannerOptions::fast())] {
        let planner = Planner::new(model.clone(), options)?;
        let mut times = Vec::new();
        let mut cost = 0.0;
        for _ in 0..21 {
            let t = Instant::now();
            cost = planner.plan(&from, &to, Payload::Truss)?.cost;
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        times.sort_by(f64::total_cmp);
        let (mut sum, mut worst, mut ratio, mut n, mut failed) = (0.0, 0.0f64, 0.0, 0, 0);
        for (a, b, load) in &cases {
            let t = Instant::now();
            let r = planner.plan(a, b, *load);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            sum += ms;
            worst = worst.max(ms);
            match r {
                Ok(p) if p.linear_max_torque <= model.torque_limit_nm && p.linear_cost > 0.0 => {
                    ratio += p.cost / p.linear_cost;
                    n += 1;
                }
                Ok(_) => {}
                Err(_) => failed += 1,
            }
        }
        println!(
            "{name:>7}: acceptance move {:.2} ms median (min {:.2}, max {:.2}), cost {cost:.4}; \
             200 random moves: mean {:.2} ms, max {:.2} ms, mean cost/straight {:.3}, {failed} failed",
            times[10],
            times[0],
            times[20],
            sum / cases.len() as f64,
            worst,
            ratio / f64::from(n),
        );
    }
    // An impossible plan: with a 0.15 N m limit nothing connects the arm straight up to the
    // arm straight down while holding a truss; the default options search the whole fine grid
    // before giving up.
    let weak = ArmModel { torque_limit_nm: 0.15, ..model.clone() };
    for (name, options) in [("default", PlannerOptions::default()), ("fast", PlannerOptions::fast())] {
        let planner = Planner::new(weak.clone(), options)?;
        let t = Instant::now();
        let r = planner.plan(&Vector4::new(0.0, 90.0, 0.0, 0.0), &Vector4::new(0.0, -90.0, 0.0, 0.0), Payload::Truss);
        println!(
            "{name:>7}: impossible plan answered in {:.2} ms ({})",
            t.elapsed().as_secs_f64() * 1e3,
            r.map_or_else(|e| e.to_string(), |_| "found a path?".into())
        );
    }
    let mut cache = PlanCache::new(Planner::default(), 64);
    cache.plan(&from, &to, Payload::Truss)?;
    let t = Instant::now();
    cache.plan(&from, &to, Payload::Truss)?;
    println!("  cache: repeated acceptance move {:.4} ms", t.elapsed().as_secs_f64() * 1e3);
    Ok(())
}

/// Random start/goal pairs whose endpoints are under the torque limit (a fixed LCG, so every
/// run measures the same motions).
fn random_cases(model: &ArmModel, n: usize) -> Vec<(Vector4<f64>, Vector4<f64>, Payload)> {
    let mut seed: u64 = 12345;
    let mut unit = move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut out = Vec::new();
    while out.len() < n {
        let mut q = || {
            let lo = model.min_vector();
            let hi = model.max_vector();
            Vector4::from_fn(|j, _| lo[j] + (hi[j] - lo[j]) * unit())
        };
        let (a, b) = (q(), q());
        let load = [Payload::None, Payload::Node, Payload::Truss][out.len() % 3];
        if check_torque(model, &a, load, "start").is_ok() && check_torque(model, &b, load, "goal").is_ok() {
            out.push((a, b, load));
        }
    }
    out
}
