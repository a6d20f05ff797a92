//! The `ccl arm` subcommands, ready for the `ccl` binary to embed:
//!
//! ```text
//! #[derive(clap::Subcommand)]
//! enum Command { /// Arm kinematics and planning
//!                Arm { #[command(subcommand)] cmd: ccl_arm::cli::ArmCommand }, ... }
//! // then: ccl_arm::cli::run(cmd, &mut std::io::stdout()) and on Err(e) print
//! //       "error: {e}" and exit with e.exit_code() (65 for unreachable / impossible).
//! ```
//!
//! Every subcommand prints a readable report, or with `--json` exactly one JSON object on one
//! line. Negative numbers are plain arguments (`ccl arm fk 30 45 -60 -75`).

use std::io::Write;
use std::str::FromStr;

use clap::Subcommand;
use nalgebra::{Vector3, Vector4};
use serde::Serialize;
use serde_json::json;

use crate::config::{ArmModel, JOINT_NAMES, Payload};
use crate::error::ArmError;
use crate::kinematics::{DEFAULT_PITCH_DEG, forward, gravity_torques, inverse, max_abs_torque};
use crate::planner::{PlanMethod, Planner};

/// Four joint angles written `Q1,Q2,Q3,Q4` (degrees), as taken by `--from` and `--to`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joints(pub [f64; 4]);

impl FromStr for Joints {
    type Err = ArmError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        if parts.len() != 4 {
            return Err(ArmError::InvalidArgument(format!("`{s}` is not four comma-separated angles Q1,Q2,Q3,Q4")));
        }
        let mut q = [0.0; 4];
        for (slot, p) in q.iter_mut().zip(&parts) {
            *slot = p.parse().map_err(|_| ArmError::InvalidArgument(format!("`{p}` in `{s}` is not a number")))?;
        }
        Ok(Joints(q))
    }
}

/// The `ccl arm` subcommands.
#[derive(Debug, Clone, PartialEq, Subcommand)]
pub enum ArmCommand {
    /// Forward kinematics: tip position (m) for joint angles Q1 Q2 Q3 Q4 (degrees).
    Fk {
        /// Joint angles in degrees: yaw, shoulder, elbow, wrist.
        #[arg(num_args = 4, required = true, allow_negative_numbers = true,
              value_names = ["Q1", "Q2", "Q3", "Q4"])]
        q: Vec<f64>,
        /// Print one JSON object {"x":..,"y":..,"z":..}.
        #[arg(long)]
        json: bool,
    },
    /// Static gravity torques (N m) at the joints for Q1 Q2 Q3 Q4 (degrees).
    Torque {
        /// Joint angles in degrees: yaw, shoulder, elbow, wrist.
        #[arg(num_args = 4, required = true, allow_negative_numbers = true,
              value_names = ["Q1", "Q2", "Q3", "Q4"])]
        q: Vec<f64>,
        /// What the gripper carries: none, node or truss.
        #[arg(long, default_value = "none")]
        payload: Payload,
        /// Print one JSON object {"tau":[4 numbers]}.
        #[arg(long)]
        json: bool,
    },
    /// Inverse kinematics (elbow-up): joint angles for a tip position X Y Z (m).
    Ik {
        /// Tip x, metres.
        #[arg(allow_negative_numbers = true)]
        x: f64,
        /// Tip y, metres.
        #[arg(allow_negative_numbers = true)]
        y: f64,
        /// Tip z, metres.
        #[arg(allow_negative_numbers = true)]
        z: f64,
        /// Gripper pitch in degrees (-90 points down).
        #[arg(long, default_value_t = DEFAULT_PITCH_DEG, allow_negative_numbers = true)]
        pitch: f64,
        /// Print one JSON object {"q":[4 numbers]}.
        #[arg(long)]
        json: bool,
    },
    /// Torque-minimising joint path between two configurations.
    Plan {
        /// Start angles Q1,Q2,Q3,Q4 in degrees.
        #[arg(long, allow_hyphen_values = true, value_name = "Q1,Q2,Q3,Q4")]
        from: Joints,
        /// Goal angles Q1,Q2,Q3,Q4 in degrees.
        #[arg(long, allow_hyphen_values = true, value_name = "Q1,Q2,Q3,Q4")]
        to: Joints,
        /// What the gripper carries: none, node or truss.
        #[arg(long, default_value = "none")]
        payload: Payload,
        /// Print one JSON object {"path":[[..],..],"cost":..,"linear_cost":..,"max_torque":..}.
        #[arg(long)]
        json: bool,
    },
}

/// Runs one subcommand with the nominal arm, writing its report to `out`.
///
/// Unreachable targets, impossible plans and out-of-range or non-finite inputs are errors
/// (exit code 65 via [`ArmError::exit_code`]); nothing is written for them.
pub fn run(cmd: ArmCommand, out: &mut dyn Write) -> Result<(), ArmError> {
    let model = ArmModel::default();
    let text = match cmd {
        ArmCommand::Fk { q, json } => fk(&model, &joints(&q)?, json)?,
        ArmCommand::Torque { q, payload, json } => torque(&model, &joints(&q)?, payload, json)?,
        ArmCommand::Ik { x, y, z, pitch, json } => ik(&model, &Vector3::new(x, y, z), pitch, json)?,
        ArmCommand::Plan { from, to, payload, json } => {
            plan(&Vector4::from(from.0), &Vector4::from(to.0), payload, json)?
        }
    };
    out.write_all(text.as_bytes()).and_then(|()| out.flush()).map_err(|e| ArmError::Output(e.to_string()))
}

fn joints(q: &[f64]) -> Result<Vector4<f64>, ArmError> {
    match q {
        [a, b, c, d] => Ok(Vector4::new(*a, *b, *c, *d)),
        _ => Err(ArmError::InvalidArgument(format!("expected 4 joint angles, got {}", q.len()))),
    }
}

fn fk(model: &ArmModel, q: &Vector4<f64>, json: bool) -> Result<String, ArmError> {
    model.check_joints(q)?;
    let p = forward(model, q);
    Ok(if json {
        format!("{}\n", json!({"x": p.x, "y": p.y, "z": p.z}))
    } else {
        format!("tip: x = {:.4} m, y = {:.4} m, z = {:.4} m (reach {:.4} m)\n", p.x, p.y, p.z, p.x.hypot(p.y))
    })
}

fn torque(model: &ArmModel, q: &Vector4<f64>, payload: Payload, json: bool) -> Result<String, ArmError> {
    model.check_joints(q)?;
    let t = gravity_torques(model, q, payload);
    if json {
        return Ok(format!("{}\n", json!({"tau": [t[0], t[1], t[2], t[3]]})));
    }
    let mut s = format!("static torques carrying {payload} (N m):\n");
    for j in 0..4 {
        s += &format!("  joint {} {:<8} {:>8.4}\n", j + 1, JOINT_NAMES[j], t[j]);
    }
    let (j, worst) = max_abs_torque(&t);
    let verdict = if worst <= model.torque_limit_nm { "within" } else { "OVER" };
    s += &format!(
        "largest |tau| {worst:.4} N m at the {}: {verdict} the limit {} N m\n",
        JOINT_NAMES[j], model.torque_limit_nm
    );
    Ok(s)
}

fn ik(model: &ArmModel, p: &Vector3<f64>, pitch: f64, json: bool) -> Result<String, ArmError> {
    let q = inverse(model, p, pitch)?;
    Ok(if json {
        format!("{}\n", json!({"q": [q[0], q[1], q[2], q[3]]}))
    } else {
        format!(
            "joints (elbow-up, pitch {pitch} deg): q1 = {:.3}, q2 = {:.3}, q3 = {:.3}, q4 = {:.3} deg\n",
            q[0], q[1], q[2], q[3]
        )
    })
}

fn plan(from: &Vector4<f64>, to: &Vector4<f64>, payload: Payload, json: bool) -> Result<String, ArmError> {
    let planner = Planner::default();
    let plan = planner.plan(from, to, payload)?;
    if json {
        // A struct rather than `json!` keeps the documented key order (path first).
        #[derive(Serialize)]
        struct PlanJson {
            path: Vec<[f64; 4]>,
            cost: f64,
            linear_cost: f64,
            max_torque: f64,
        }
        let v = PlanJson {
            path: plan.path.iter().map(|q| [q[0], q[1], q[2], q[3]]).collect(),
            cost: plan.cost,
            linear_cost: plan.linear_cost,
            max_torque: plan.max_torque,
        };
        let text = serde_json::to_string(&v).map_err(|e| ArmError::Output(e.to_string()))?;
        return Ok(format!("{text}\n"));
    }
    let how = match plan.method {
        PlanMethod::Trivial => "no motion needed",
        PlanMethod::Linear => "the straight joint path is best",
        PlanMethod::Searched => "grid search + refinement",
    };
    let saving = if plan.linear_cost > 0.0 { 100.0 * (1.0 - plan.cost / plan.linear_cost) } else { 0.0 };
    let limit = planner.model().torque_limit_nm;
    let mut s = format!(
        "planned path carrying {payload}: {} points ({how})\n\
         cost {:.4} N^2 m^2 deg; straight joint path {:.4} ({saving:.1}% saved)\n\
         max |tau| {:.4} N m (straight path {:.4}; limit {limit})\n",
        plan.path.len(),
        plan.cost,
        plan.linear_cost,
        plan.max_torque,
        plan.linear_max_torque,
    );
    // Every 10th waypoint keeps the report readable; --json has all of them.
    let last = plan.path.len() - 1;
    for (i, q) in plan.path.iter().enumerate() {
        if i % 10 == 0 || i == last {
            s += &format!("  {i:>4}: {:>8.3} {:>8.3} {:>8.3} {:>8.3}\n", q[0], q[1], q[2], q[3]);
        }
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser, Debug)]
    struct Wrapper {
        #[command(subcommand)]
        cmd: ArmCommand,
    }

    fn parse(args: &[&str]) -> ArmCommand {
        let mut full = vec!["arm"];
        full.extend_from_slice(args);
        Wrapper::try_parse_from(full).unwrap_or_else(|e| panic!("{e}")).cmd
    }

    fn run_text(args: &[&str]) -> String {
        let mut out = Vec::new();
        run(parse(args), &mut out).unwrap();
        String::from_utf8(out).unwrap()
    }

    fn run_json(args: &[&str]) -> serde_json::Value {
        serde_json::from_str(run_text(args).lines().last().unwrap()).unwrap()
    }

    #[test]
    fn negative_numbers_are_positional_values() {
        assert_eq!(
            parse(&["fk", "30", "45", "-60", "-75"]),
            ArmCommand::Fk { q: vec![30.0, 45.0, -60.0, -75.0], json: false }
        );
        assert!(matches!(
            parse(&["ik", "0.12", "-0.08", "0.05", "--pitch", "-45", "--json"]),
            ArmCommand::Ik { y, pitch, json: true, .. } if y == -0.08 && pitch == -45.0
        ));
        assert!(matches!(
            parse(&["plan", "--from", "-10,20,-30,40", "--to", "0,0,0,0", "--payload", "truss"]),
            ArmCommand::Plan { from, payload: Payload::Truss, .. } if from.0 == [-10.0, 20.0, -30.0, 40.0]
        ));
        // Wrong counts and bad payloads are usage errors from clap.
        assert!(Wrapper::try_parse_from(["arm", "fk", "1", "2", "3"]).is_err());
        assert!(Wrapper::try_parse_from(["arm", "torque", "0", "0", "0", "0", "--payload", "x"]).is_err());
        assert!(Wrapper::try_parse_from(["arm", "plan", "--from", "1,2,3", "--to", "0,0,0,0"]).is_err());
    }

    #[test]
    fn fk_json_by_hand() {
        // See kinematics::forward tests: (0.1448889, 0.0836516, 0.0648288).
        let v = run_json(&["fk", "30", "45", "-60", "-75", "--json"]);
        assert!((v["x"].as_f64().unwrap() - 0.1448889).abs() < 1e-6, "{v}");
        assert!((v["y"].as_f64().unwrap() - 0.0836516).abs() < 1e-6, "{v}");
        assert!((v["z"].as_f64().unwrap() - 0.0648288).abs() < 1e-6, "{v}");
    }

    #[test]
    fn torque_json_by_hand() {
        // Stretched arm with a truss: (0, 0.678852, 0.301167, 0.070632).
        let v = run_json(&["torque", "0", "0", "0", "0", "--payload", "truss", "--json"]);
        let tau: Vec<f64> = v["tau"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let want = [0.0, 0.678852, 0.301167, 0.070632];
        for k in 0..4 {
            assert!((tau[k] - want[k]).abs() < 1e-6, "{tau:?}");
        }
    }

    #[test]
    fn ik_json_by_hand() {
        // See kinematics::inverse tests: (-33.6901, 54.3125, -85.1240, -59.1885).
        let v = run_json(&["ik", "0.12", "-0.08", "0.05", "--json"]);
        let q: Vec<f64> = v["q"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let want = [-33.6901, 54.3125, -85.1240, -59.1885];
        for k in 0..4 {
            assert!((q[k] - want[k]).abs() < 1e-3, "{q:?}");
        }
    }

    #[test]
    fn plan_json_shape() {
        let v = run_json(&["plan", "--from", "0,60,-120,-30", "--to", "60,20,-40,-70", "--payload", "truss", "--json"]);
        // One line, keys in the documented order.
        let text =
            run_text(&["plan", "--from", "0,60,-120,-30", "--to", "60,20,-40,-70", "--payload", "truss", "--json"]);
        assert_eq!(text.lines().count(), 1);
        assert!(text.starts_with("{\"path\":[[0.0,60.0,-120.0,-30.0],"), "{text}");
        let path = v["path"].as_array().unwrap();
        assert_eq!(path[0], json!([0.0, 60.0, -120.0, -30.0]));
        assert_eq!(path[path.len() - 1], json!([60.0, 20.0, -40.0, -70.0]));
        let cost = v["cost"].as_f64().unwrap();
        let linear = v["linear_cost"].as_f64().unwrap();
        assert!(cost < linear, "{cost} vs {linear}");
        assert!(v["max_torque"].as_f64().unwrap() <= 0.6);
    }

    #[test]
    fn human_output_is_readable() {
        let mut out = Vec::new();
        run(parse(&["torque", "0", "0", "0", "0", "--payload", "truss"]), &mut out).unwrap();
        let s = String::from_utf8(out).unwrap();
        assert!(s.contains("OVER the limit"), "{s}");
        let mut out = Vec::new();
        run(parse(&["plan", "--from", "0,60,-120,-30", "--to", "60,20,-40,-70"]), &mut out).unwrap();
        let s = String::from_utf8(out).unwrap();
        assert!(s.contains("saved") && s.contains("cost"), "{s}");
    }

    #[test]
    fn errors_map_to_exit_65() {
        for args in [
            vec!["ik", "0.5", "0", "0"],
            vec!["fk", "0", "0", "90", "0"],
            vec!["fk", "NaN", "0", "0", "0"],
            vec!["plan", "--from", "0,60,-120,-30", "--to", "0,0,0,0", "--payload", "truss"],
        ] {
            let mut out = Vec::new();
            let e = run(parse(&args), &mut out).unwrap_err();
            assert_eq!(e.exit_code(), 65, "{args:?}: {e}");
            assert!(out.is_empty());
            assert!(!e.to_string().contains('\n'));
        }
    }

    #[test]
    fn write_failure_is_an_output_error() {
        struct Broken;
        impl Write for Broken {
            fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
                Err(std::io::Error::other("closed"))
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        let e = run(parse(&["fk", "0", "0", "0", "0"]), &mut Broken).unwrap_err();
        assert_eq!(e.exit_code(), 74);
    }
}
