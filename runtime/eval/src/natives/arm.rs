//! The `arm` native module: kinematics, static torques and planning of the nominal testbed arm
//! (crate `ccl-arm`, `docs/kinematics.md`), declared for CCL in the bundled `stdlib/arm.ccl`.
//!
//! Angles are degrees, lengths metres, torques N m. Joint configurations are lists of four
//! numbers `{ q1, q2, q3, q4 }` (yaw, shoulder, elbow, wrist); integers are accepted wherever
//! reals are expected. Results are lists of reals. Every bad input (a list of the wrong length,
//! a non-number, NaN, an angle outside its joint range, an unreachable target, an unknown
//! payload, an impossible plan) is a run-time error whose message names the culprit.

use super::{NativeError, NativeModule, args};
use crate::value::Value;
use ccl_arm::kinematics::{forward, gravity_torques, inverse, max_abs_torque};
use ccl_arm::{ArmError, ArmModel, Payload, Planner};
use std::rc::Rc;

/// Argument `i` as four joint angles in degrees.
fn joints(a: &[Value], i: usize) -> Result<[f64; 4], NativeError> {
    let list = match a.get(i) {
        Some(Value::List(l)) => l,
        Some(v) => {
            return Err(NativeError::msg(format!(
                "argument {} must be a list of 4 joint angles {{ q1, q2, q3, q4 }}, not a {}",
                i + 1,
                v.kind()
            )));
        }
        None => return Err(NativeError::msg(format!("missing argument {}", i + 1))),
    };
    if list.len() != 4 {
        return Err(NativeError::msg(format!(
            "argument {} must be a list of 4 joint angles {{ q1, q2, q3, q4 }}, not {} values",
            i + 1,
            list.len()
        )));
    }
    let mut q = [0.0; 4];
    for (k, (slot, v)) in q.iter_mut().zip(list.iter()).enumerate() {
        *slot = v.as_real().ok_or_else(|| {
            NativeError::msg(format!(
                "joint angle {} of argument {} must be a number, not a {}",
                k + 1,
                i + 1,
                v.kind()
            ))
        })?;
    }
    Ok(q)
}

/// Argument `i` as a payload name.
fn payload(a: &[Value], i: usize) -> Result<Payload, NativeError> {
    let s = args::string(a, i)?;
    match s {
        "none" => Ok(Payload::None),
        "node" => Ok(Payload::Node),
        "truss" => Ok(Payload::Truss),
        _ => Err(NativeError::msg(format!("unknown payload {s:?} (use \"none\", \"node\" or \"truss\")"))),
    }
}

fn reals(xs: impl IntoIterator<Item = f64>) -> Value {
    Value::list(xs.into_iter().map(Value::Real).collect())
}

fn fail(e: ArmError) -> NativeError {
    NativeError::msg(e.to_string())
}

/// Builds the `arm` module for the nominal arm of issue 8 (`ArmModel::default()`).
pub fn module() -> NativeModule {
    let model = Rc::new(ArmModel::default());
    let planner = Rc::new(Planner::default());
    let mut m = NativeModule::new();

    let md = model.clone();
    m.add("fk", 1, move |a| {
        let q = joints(a, 0)?.into();
        md.check_joints(&q).map_err(fail)?;
        let p = forward(&md, &q);
        Ok(reals([p.x, p.y, p.z]))
    });

    let md = model.clone();
    m.add("ik", 4, move |a| {
        let tip = [args::real(a, 0)?, args::real(a, 1)?, args::real(a, 2)?].into();
        let q = inverse(&md, &tip, args::real(a, 3)?).map_err(fail)?;
        Ok(reals(q.iter().copied()))
    });

    let md = model.clone();
    m.add("reachable", 4, move |a| {
        let tip = [args::real(a, 0)?, args::real(a, 1)?, args::real(a, 2)?].into();
        match inverse(&md, &tip, args::real(a, 3)?) {
            Ok(_) => Ok(Value::Bool(true)),
            Err(ArmError::Unreachable { .. }) => Ok(Value::Bool(false)),
            Err(e) => Err(fail(e)),
        }
    });

    let md = model.clone();
    m.add("torque", 2, move |a| {
        let q = joints(a, 0)?.into();
        let p = payload(a, 1)?;
        md.check_joints(&q).map_err(fail)?;
        Ok(reals(gravity_torques(&md, &q, p).iter().copied()))
    });

    let md = model.clone();
    m.add("max_torque", 2, move |a| {
        let q = joints(a, 0)?.into();
        let p = payload(a, 1)?;
        md.check_joints(&q).map_err(fail)?;
        Ok(Value::Real(max_abs_torque(&gravity_torques(&md, &q, p)).1))
    });

    let md = model;
    m.add("torque_limit", 0, move |_| Ok(Value::Real(md.torque_limit_nm)));

    m.add("plan", 3, move |a| {
        let from = joints(a, 0)?.into();
        let to = joints(a, 1)?.into();
        let p = payload(a, 2)?;
        let plan = planner.plan(&from, &to, p).map_err(fail)?;
        Ok(Value::record(&[
            ("path", Value::list(plan.path.iter().map(|q| reals(q.iter().copied())).collect())),
            ("cost", Value::Real(plan.cost)),
            ("linear_cost", Value::Real(plan.linear_cost)),
            ("max_torque", Value::Real(plan.max_torque)),
        ]))
    });
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn call(name: &str, a: &[Value]) -> Result<Value, NativeError> {
        let m = module();
        (m.functions[name].func)(a)
    }

    fn shown(r: Result<Value, NativeError>) -> String {
        match r {
            Ok(v) => crate::value::show(&v),
            Err(e) => format!("{e:?}"),
        }
    }

    fn list(xs: &[f64]) -> Value {
        reals(xs.iter().copied())
    }

    fn nums(v: &Value) -> Vec<f64> {
        v.as_list().unwrap().iter().map(|x| x.as_real().unwrap()).collect()
    }

    #[test]
    fn fk_accepts_integers_and_matches_the_formula() {
        // All zero: every link horizontal, r = 0.26, z = 0.08.
        let ints = Value::list(vec![Value::Int(0); 4]);
        let p = nums(&call("fk", &[ints]).unwrap());
        assert!((p[0] - 0.26).abs() < 1e-12 && p[1].abs() < 1e-12 && (p[2] - 0.08).abs() < 1e-12);
    }

    #[test]
    fn bad_inputs_are_errors_not_panics() {
        for (name, a) in [
            ("fk", vec![list(&[1.0, 2.0, 3.0])]),
            ("fk", vec![Value::Int(3)]),
            ("fk", vec![Value::list(vec![Value::str("x"); 4])]),
            ("fk", vec![list(&[f64::NAN, 0.0, 0.0, 0.0])]),
            ("fk", vec![list(&[100.0, 0.0, 0.0, 0.0])]),
            ("ik", vec![Value::Real(0.5), Value::Real(0.0), Value::Real(0.0), Value::Real(-90.0)]),
            ("ik", vec![Value::Real(f64::NAN), Value::Real(0.0), Value::Real(0.0), Value::Real(-90.0)]),
            ("ik", vec![Value::str("x"), Value::Real(0.0), Value::Real(0.0), Value::Real(-90.0)]),
            ("torque", vec![list(&[0.0; 4]), Value::str("brick")]),
            ("torque", vec![list(&[0.0, 0.0, -170.0, 0.0]), Value::str("none")]),
            ("plan", vec![list(&[0.0; 4]), list(&[0.0; 3]), Value::str("none")]),
            ("reachable", vec![Value::Real(f64::INFINITY), Value::Real(0.0), Value::Real(0.0), Value::Real(0.0)]),
            ("fk", vec![]),
        ] {
            assert!(matches!(call(name, &a), Err(NativeError::Failed(_))), "{name} {a:?}");
        }
        let e = call("ik", &[Value::Real(0.5), Value::Real(0.0), Value::Real(0.0), Value::Int(-90)]);
        assert_eq!(
            e.err(),
            Some(NativeError::msg(
                "target (0.5000, 0.0000, 0.0000) m with pitch -90 deg is unreachable: the wrist would be \
                 0.5004 m from the shoulder, beyond the reach 0.2000 m"
            ))
        );
    }

    #[test]
    fn reachable_ik_torque_and_plan() {
        let r = |x: f64| Value::Real(x);
        assert_eq!(shown(call("reachable", &[r(0.1), r(0.0), r(0.02), r(-90.0)])), "true");
        assert_eq!(shown(call("reachable", &[r(0.5), r(0.0), r(0.0), r(-90.0)])), "false");
        let q = nums(&call("ik", &[r(0.1), Value::Int(0), r(0.02), Value::Int(-90)]).unwrap());
        for (a, b) in q.iter().zip([0.0, 60.0, -120.0, -30.0]) {
            assert!((a - b).abs() < 1e-9, "{q:?}");
        }
        let tau = nums(&call("torque", &[list(&[0.0; 4]), Value::str("none")]).unwrap());
        assert_eq!(tau.len(), 4);
        assert_eq!(tau[0], 0.0);
        let plan = call("plan", &[list(&[0.0; 4]), list(&[10.0, 0.0, 0.0, 0.0]), Value::str("none")]).unwrap();
        let Value::Record(rec) = &plan else { panic!("{plan:?}") };
        let path = rec.get(crate::symbols::intern("path")).unwrap().as_list().unwrap();
        assert!(path.len() >= 6);
        assert_eq!(shown(call("torque_limit", &[])), "0.600000");
    }
}
