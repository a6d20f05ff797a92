//! Prints the joint configuration, tip point and truss torque of every target of every arm of
//! the nominal tile (the table in docs/kinematics.md), and the planned motion time from the
//! front hand-over point to each cradle.
//!
//! `cargo run -p ccl-arm --example tile_targets`

use ccl_arm::kinematics::{gravity_torques, max_abs_torque};
use ccl_arm::stream::{DEFAULT_MAX_SPEED_DEG_S, StreamConfig, stream_duration_s};
use ccl_arm::{ArmId, ArmModel, Payload, Planner, Target, TileGeometry};

fn main() -> Result<(), ccl_arm::ArmError> {
    let model = ArmModel::default();
    let tile = TileGeometry::default();
    let planner = Planner::default();
    let cfg = StreamConfig::default();
    println!(
        "| arm | target | tip in tile frame (m) | q1, q2, q3, q4 (deg) | max tau, truss (N m) | from hand-over (s at {DEFAULT_MAX_SPEED_DEG_S} deg/s) |"
    );
    println!("|---|---|---|---|---|---|");
    for arm in [ArmId::C, ArmId::B, ArmId::A] {
        let mut targets: Vec<Target> = arm.placement_order().iter().map(|&p| Target::Cradle(p)).collect();
        targets.extend([Target::Feeder, Target::HandOverBack, Target::HandOverFront]);
        let handover = tile.target_config(&model, arm, Target::HandOverFront)?;
        for t in targets {
            let p = tile.target_point(arm, t)?.point;
            let q = tile.target_config(&model, arm, t)?;
            let (_, tau) = max_abs_torque(&gravity_torques(&model, &q, Payload::Truss));
            let secs = match t {
                Target::Cradle(_) => {
                    let plan = planner.plan(&handover, &q, Payload::Truss)?;
                    format!("{:.2}", stream_duration_s(&plan.path, &cfg)?)
                }
                _ => "-".to_string(),
            };
            let name = match t {
                Target::Cradle(k) => format!("cradle {k}"),
                other => format!("{other:?}"),
            };
            println!(
                "| {arm} | {name} | ({:.3}, {:.3}, {:.3}) | {:.1}, {:.1}, {:.1}, {:.1} | {tau:.3} | {secs} |",
                p.x, p.y, p.z, q[0], q[1], q[2], q[3]
            );
        }
    }
    Ok(())
}
