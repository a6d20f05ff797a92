//! Planner properties on random motions, and the motions a simulated tile performs.

use ccl_arm::geometry::{Target, TileGeometry};
use ccl_arm::kinematics::{check_torque, gravity_torques};
use ccl_arm::planner::step_length;
use ccl_arm::stream::{StreamConfig, decode_joint, motion_duration_s, setpoints, stream_duration_s, stream_path};
use ccl_arm::{ArmId, ArmModel, Payload, PlanCache, Planner, PlannerOptions};
use nalgebra::Vector4;
use proptest::prelude::*;

fn config() -> impl Strategy<Value = Vector4<f64>> {
    (-90.0..=90.0f64, -90.0..=90.0f64, -150.0..=30.0f64, -90.0..=90.0f64)
        .prop_map(|(a, b, c, d)| Vector4::new(a, b, c, d))
}

fn payload() -> impl Strategy<Value = Payload> {
    prop_oneof![Just(Payload::None), Just(Payload::Node), Just(Payload::Truss)]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn random_plans_keep_every_promise(from in config(), to in config(), load in payload()) {
        let m = ArmModel::default();
        prop_assume!(check_torque(&m, &from, load, "start").is_ok());
        prop_assume!(check_torque(&m, &to, load, "goal").is_ok());
        let planner = Planner::new(m.clone(), PlannerOptions::fast()).unwrap();
        match planner.plan(&from, &to, load) {
            Ok(plan) => {
                prop_assert_eq!(plan.path.first(), Some(&from));
                prop_assert_eq!(plan.path.last(), Some(&to));
                for w in plan.path.windows(2) {
                    prop_assert!(step_length(&w[0], &w[1]) <= 2.0 + 1e-9);
                }
                for q in &plan.path {
                    prop_assert!(m.check_joints(q).is_ok());
                    prop_assert!(gravity_torques(&m, q, load).amax() <= m.torque_limit_nm);
                }
                prop_assert!(plan.max_torque <= m.torque_limit_nm);
                if plan.linear_max_torque <= m.torque_limit_nm {
                    prop_assert!(plan.cost <= plan.linear_cost + 1e-12);
                }
            }
            // Feasible endpoints can still be disconnected by the torque limit.
            Err(e) => prop_assert!(e.to_string().contains("no path"), "{}", e),
        }
    }
}

#[test]
fn a_tile_cycle_plans_streams_and_caches() {
    // Each arm: home -> feeder (empty), feeder -> back hand-over (loaded), front hand-over ->
    // every cradle it places (loaded), cradle -> home (empty). Run the cycle twice: the second
    // round is answered from the cache.
    let m = ArmModel::default();
    let g = TileGeometry::default();
    let mut cache = PlanCache::new(Planner::default(), 256);
    let cfg = StreamConfig::default();
    let mut first_round_misses = 0;
    for round in 0..2 {
        for arm in ArmId::ALL {
            let at = |t| g.target_config(&m, arm, t).unwrap();
            let mut moves = vec![
                (g.home_config(), at(Target::Feeder), Payload::None),
                (at(Target::Feeder), at(Target::HandOverBack), Payload::Truss),
                (at(Target::Feeder), at(Target::HandOverBack), Payload::Node),
            ];
            for &pos in arm.placement_order() {
                let c = at(Target::Cradle(pos));
                moves.push((at(Target::HandOverFront), c, Payload::Truss));
                moves.push((c, g.home_config(), Payload::None));
            }
            for (from, to, load) in moves {
                let plan = cache.plan(&from, &to, load).unwrap_or_else(|e| panic!("arm {arm}: {e}"));
                assert!(plan.max_torque <= m.torque_limit_nm);
                let t = motion_duration_s(&plan.path, cfg.max_speed_deg_s).unwrap();
                let t_bus = stream_duration_s(&plan.path, &cfg).unwrap();
                assert!(t > 0.0 && t < 10.0, "{t}");
                assert!(t_bus >= t && t_bus < t + 1.0 / 60.0 + 1e-12);
                let frames = stream_path(&m, arm, &plan.path, &cfg).unwrap();
                assert_eq!(frames.len(), setpoints(&plan.path, &cfg).unwrap().len() * 4);
                // The last four frames command exactly the goal (to 0.01 degree).
                let last = &frames[frames.len() - 4..];
                for (j, f) in last.iter().enumerate() {
                    assert_eq!(f.id, 0x100 | u16::from(arm.joint_node_ids()[j]));
                    let q = decode_joint(&m, j, &f.data).unwrap();
                    assert!((q - to[j]).abs() <= 0.005 + 1e-9, "{q} vs {}", to[j]);
                }
            }
        }
        if round == 0 {
            first_round_misses = cache.misses();
        }
    }
    // The second round planned nothing new. (The first already hits: the three arms see
    // the feeder and hand-over points at the same place relative to their bases.)
    assert_eq!(cache.misses(), first_round_misses);
    assert!(cache.hits() > cache.misses());
}
