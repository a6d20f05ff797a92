//! Turning a planned path into timed set-points and CKBot set-position frames.
//!
//! The path is followed at a constant speed of the fastest-moving joint (`max_speed_deg_s`);
//! all joints move together and arrive together at every waypoint, so a segment takes
//! `largest joint change / speed` seconds. Set-points are sampled at the servo loop rate
//! (bus.md: 60 Hz) at `t = k / rate`, `k = 1..=N`, `N = ceil(duration * rate)`; the last one is
//! exactly the goal, so a motion is complete on the bus at `N / rate` seconds.
//!
//! Each set-point becomes one set-position frame per joint (bus.md section 1): standard id
//! `0x100 | node id`, payload the servo angle as int16 little-endian hundredths of a degree in
//! -9000..9000. The servo angle is the joint angle minus the joint's
//! [`ArmModel::servo_zero_deg`] mounting offset. The frames are plain data, independent of any
//! bus implementation.

use nalgebra::Vector4;

use crate::config::{ArmId, ArmModel, JOINT_NAMES, SERVO_TRAVEL_DEG};
use crate::error::{ArmError, finite};
use crate::planner::step_length;

/// The CKBot servo loop rate, Hz (bus.md).
pub const SERVO_RATE_HZ: f64 = 60.0;

/// Default top joint speed, degrees per second (an assumption for the simulated servos).
pub const DEFAULT_MAX_SPEED_DEG_S: f64 = 60.0;

/// Upper bound on the set-points of one motion, so absurd inputs (a speed of 1e-300) fail
/// cleanly instead of exhausting memory.
const MAX_SETPOINTS: f64 = 1_000_000.0;

/// Timing of a streamed motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamConfig {
    /// Set-point rate, Hz.
    pub rate_hz: f64,
    /// Speed of the fastest-moving joint, degrees per second.
    pub max_speed_deg_s: f64,
}

impl Default for StreamConfig {
    fn default() -> Self {
        StreamConfig { rate_hz: SERVO_RATE_HZ, max_speed_deg_s: DEFAULT_MAX_SPEED_DEG_S }
    }
}

/// One joint-space set-point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetPoint {
    /// Time since the start of the motion, seconds.
    pub t_s: f64,
    /// Commanded joint angles, degrees.
    pub q: Vector4<f64>,
}

/// One CKBot set-position frame, as plain data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameData {
    /// Standard 11-bit identifier, `0x100 | node id`.
    pub id: u16,
    /// Servo angle, int16 little-endian hundredths of a degree.
    pub data: [u8; 2],
    /// Time since the start of the motion, microseconds (integral, so frames order and compare
    /// exactly).
    pub t_us: u64,
}

impl FrameData {
    /// The frame's time since the start of the motion, seconds.
    pub fn t_s(&self) -> f64 {
        self.t_us as f64 / 1e6
    }
}

/// The set-position identifier of a CKBot node (`0x100 | nid`).
pub fn set_position_id(node_id: u8) -> u16 {
    0x100 | u16::from(node_id)
}

/// The position-report identifier of a CKBot node (`0x200 | nid`).
pub fn position_report_id(node_id: u8) -> u16 {
    0x200 | u16::from(node_id)
}

/// Seconds needed to follow `path` with the fastest joint at `max_speed_deg_s`.
pub fn motion_duration_s(path: &[Vector4<f64>], max_speed_deg_s: f64) -> Result<f64, ArmError> {
    check_path(path)?;
    let v = positive("max speed", max_speed_deg_s)?;
    let len: f64 = path.windows(2).map(|w| step_length(&w[0], &w[1])).sum();
    Ok(len / v)
}

/// Seconds until the last streamed set-point of `path` (the duration rounded up to whole
/// servo-loop periods); the time at which a simulated action can complete.
pub fn stream_duration_s(path: &[Vector4<f64>], cfg: &StreamConfig) -> Result<f64, ArmError> {
    let n = setpoint_count(motion_duration_s(path, cfg.max_speed_deg_s)?, cfg.rate_hz)?;
    Ok(n as f64 / cfg.rate_hz)
}

/// Samples `path` into set-points at `cfg.rate_hz`; the last is exactly the path's goal. A
/// path without motion gives one set-point at `t = 0` holding its configuration.
pub fn setpoints(path: &[Vector4<f64>], cfg: &StreamConfig) -> Result<Vec<SetPoint>, ArmError> {
    let total = motion_duration_s(path, cfg.max_speed_deg_s)?;
    let n = setpoint_count(total, cfg.rate_hz)?;
    let goal = path[path.len() - 1];
    if n == 0 {
        return Ok(vec![SetPoint { t_s: 0.0, q: goal }]);
    }
    // Segment end times.
    let mut ends = Vec::with_capacity(path.len() - 1);
    let mut t = 0.0;
    for w in path.windows(2) {
        t += step_length(&w[0], &w[1]) / cfg.max_speed_deg_s;
        ends.push(t);
    }
    let mut out = Vec::with_capacity(n);
    let mut seg = 0;
    for k in 1..=n {
        let tk = k as f64 / cfg.rate_hz;
        if k == n {
            out.push(SetPoint { t_s: tk, q: goal });
            break;
        }
        while seg + 1 < ends.len() && ends[seg] < tk {
            seg += 1;
        }
        let t0 = if seg == 0 { 0.0 } else { ends[seg - 1] };
        let dur = ends[seg] - t0;
        let u = if dur > 0.0 { ((tk - t0) / dur).clamp(0.0, 1.0) } else { 1.0 };
        let q = path[seg] + (path[seg + 1] - path[seg]) * u;
        out.push(SetPoint { t_s: tk, q });
    }
    Ok(out)
}

/// Encodes joint `joint` (0-based) at `q_deg` as a set-position payload: the servo angle
/// `q - servo_zero` in int16 little-endian hundredths of a degree, which must lie within
/// -9000..9000.
pub fn encode_joint(model: &ArmModel, joint: usize, q_deg: f64) -> Result<[u8; 2], ArmError> {
    let Some(&zero) = model.servo_zero_deg.get(joint) else {
        return Err(ArmError::InvalidArgument(format!("joint index {joint} is not 0..3")));
    };
    let servo = finite("joint angle", q_deg)? - zero;
    let hundredths = (servo * 100.0).round();
    let max = SERVO_TRAVEL_DEG * 100.0;
    if !(-max..=max).contains(&hundredths) {
        return Err(ArmError::InvalidArgument(format!(
            "joint {} ({}) at {q_deg} deg is servo angle {servo} deg, outside +-{SERVO_TRAVEL_DEG}",
            joint + 1,
            JOINT_NAMES[joint]
        )));
    }
    Ok((hundredths as i16).to_le_bytes())
}

/// Decodes a set-position or position-report payload of joint `joint` back into a joint
/// angle in degrees (inverse of [`encode_joint`], to 0.01 deg). The slack code 9001 and short
/// payloads are errors.
pub fn decode_joint(model: &ArmModel, joint: usize, data: &[u8]) -> Result<f64, ArmError> {
    let Some(&zero) = model.servo_zero_deg.get(joint) else {
        return Err(ArmError::InvalidArgument(format!("joint index {joint} is not 0..3")));
    };
    let [lo, hi] = data
        .get(..2)
        .and_then(|d| <[u8; 2]>::try_from(d).ok())
        .ok_or_else(|| ArmError::InvalidArgument("a position payload needs 2 bytes".into()))?;
    let v = i16::from_le_bytes([lo, hi]);
    if v.unsigned_abs() > 9000 {
        return Err(ArmError::InvalidArgument(format!("position value {v} is outside -9000..9000")));
    }
    Ok(f64::from(v) / 100.0 + zero)
}

/// The set-position frames for `setpoints` on `arm`'s joints: four frames per set-point (joints
/// 1-4, node ids from [`ArmId::joint_node_ids`]), time-stamped with the set-point's time.
pub fn frames(model: &ArmModel, arm: ArmId, setpoints: &[SetPoint]) -> Result<Vec<FrameData>, ArmError> {
    let ids = arm.joint_node_ids();
    let mut out = Vec::with_capacity(setpoints.len() * 4);
    for sp in setpoints {
        let t_us = (finite("set-point time", sp.t_s)?.max(0.0) * 1e6).round() as u64;
        for (j, &nid) in ids.iter().enumerate() {
            out.push(FrameData { id: set_position_id(nid), data: encode_joint(model, j, sp.q[j])?, t_us });
        }
    }
    Ok(out)
}

/// [`setpoints`] followed by [`frames`]: the whole frame stream of one motion.
pub fn stream_path(
    model: &ArmModel,
    arm: ArmId,
    path: &[Vector4<f64>],
    cfg: &StreamConfig,
) -> Result<Vec<FrameData>, ArmError> {
    frames(model, arm, &setpoints(path, cfg)?)
}

fn check_path(path: &[Vector4<f64>]) -> Result<(), ArmError> {
    if path.is_empty() {
        return Err(ArmError::InvalidArgument("the path is empty".into()));
    }
    for q in path {
        for j in 0..4 {
            // (The name is spelled out only for the error: a path has hundreds of points.)
            if !q[j].is_finite() {
                finite(&format!("path joint {}", j + 1), q[j])?;
            }
        }
    }
    Ok(())
}

fn positive(what: &str, v: f64) -> Result<f64, ArmError> {
    if finite(what, v)? > 0.0 {
        Ok(v)
    } else {
        Err(ArmError::InvalidArgument(format!("{what} must be positive, got {v}")))
    }
}

fn setpoint_count(duration_s: f64, rate_hz: f64) -> Result<usize, ArmError> {
    let rate = positive("rate", rate_hz)?;
    // The 1e-9 slack keeps a duration of exactly k periods at k set-points despite rounding.
    let n = (duration_s * rate - 1e-9).ceil().max(0.0);
    if n > MAX_SETPOINTS {
        return Err(ArmError::InvalidArgument(format!(
            "the motion would need {n} set-points, more than {MAX_SETPOINTS}"
        )));
    }
    Ok(n as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path() -> Vec<Vector4<f64>> {
        // 30 degrees of elbow, then 15 degrees of yaw: 45 degrees of path.
        vec![
            Vector4::new(0.0, 0.0, -60.0, 0.0),
            Vector4::new(0.0, 0.0, -30.0, 0.0),
            Vector4::new(15.0, 0.0, -30.0, 0.0),
        ]
    }

    #[test]
    fn duration_and_sampling_by_hand() {
        // 45 degrees at 60 deg/s = 0.75 s = 45 periods of 1/60 s.
        let cfg = StreamConfig::default();
        assert!((motion_duration_s(&path(), 60.0).unwrap() - 0.75).abs() < 1e-12);
        assert!((stream_duration_s(&path(), &cfg).unwrap() - 0.75).abs() < 1e-12);
        let sp = setpoints(&path(), &cfg).unwrap();
        assert_eq!(sp.len(), 45);
        // After 10 periods (1/6 s) the elbow has moved 10 degrees.
        assert!((sp[9].q[2] - -50.0).abs() < 1e-9 && sp[9].q[0] == 0.0);
        // After 40 periods: 30 degrees of elbow plus 10 of yaw.
        assert!((sp[39].q[0] - 10.0).abs() < 1e-9 && (sp[39].q[2] - -30.0).abs() < 1e-9);
        assert_eq!(sp[44].q, path()[2]);
        assert!((sp[44].t_s - 0.75).abs() < 1e-12);
        // Consecutive set-points never move a joint faster than the speed allows.
        for w in sp.windows(2) {
            assert!(step_length(&w[0].q, &w[1].q) <= 1.0 + 1e-9);
        }
    }

    #[test]
    fn duration_rounds_up_to_whole_periods() {
        // 1 degree at 50 deg/s = 0.02 s: 1.2 periods, so 2 set-points, done at 2/60 s.
        let p = [Vector4::zeros(), Vector4::new(1.0, 0.0, 0.0, 0.0)];
        let cfg = StreamConfig { rate_hz: 60.0, max_speed_deg_s: 50.0 };
        assert_eq!(setpoints(&p, &cfg).unwrap().len(), 2);
        assert!((stream_duration_s(&p, &cfg).unwrap() - 2.0 / 60.0).abs() < 1e-12);
    }

    #[test]
    fn encoding_by_hand() {
        let m = ArmModel::default();
        // Shoulder at 45.5 deg: 4550 = 0x11C6 -> C6 11.
        assert_eq!(encode_joint(&m, 1, 45.5).unwrap(), [0xC6, 0x11]);
        // Elbow at -120 deg with its servo zero at -60: servo -60 deg = -6000 = 0xE890.
        assert_eq!(encode_joint(&m, 2, -120.0).unwrap(), [0x90, 0xE8]);
        // Elbow at its limits -150 / 30: servo -90 / +90 -> -9000 (0xDCD8) / 9000 (0x2328).
        assert_eq!(encode_joint(&m, 2, -150.0).unwrap(), [0xD8, 0xDC]);
        assert_eq!(encode_joint(&m, 2, 30.0).unwrap(), [0x28, 0x23]);
        assert!(encode_joint(&m, 2, 31.0).is_err());
        assert!(encode_joint(&m, 0, f64::NAN).is_err());
        assert!(encode_joint(&m, 4, 0.0).is_err());
        assert_eq!(decode_joint(&m, 2, &[0x90, 0xE8]).unwrap(), -120.0);
        assert!(decode_joint(&m, 2, &[0x29, 0x23]).is_err()); // 9001 = slack
        assert!(decode_joint(&m, 2, &[0x29]).is_err());
    }

    #[test]
    fn frames_carry_node_ids_and_times() {
        let m = ArmModel::default();
        let cfg = StreamConfig::default();
        let f = stream_path(&m, ArmId::B, &path(), &cfg).unwrap();
        assert_eq!(f.len(), 45 * 4);
        assert_eq!(f[..4].iter().map(|x| x.id).collect::<Vec<_>>(), vec![0x121, 0x122, 0x123, 0x124]);
        assert_eq!(f[0].t_us, 16_667);
        assert_eq!(f[179].t_us, 750_000);
        // Last elbow frame: -30 deg - (-60) = servo 30 deg = 3000 = 0x0BB8.
        assert_eq!(f[178].data, [0xB8, 0x0B]);
        assert_eq!(position_report_id(0x13), 0x213);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let cfg = StreamConfig::default();
        assert!(setpoints(&[], &cfg).is_err());
        assert!(motion_duration_s(&path(), 0.0).is_err());
        assert!(motion_duration_s(&path(), f64::NAN).is_err());
        let slow = StreamConfig { rate_hz: 60.0, max_speed_deg_s: 1e-300 };
        assert!(setpoints(&path(), &slow).is_err());
        let nan = [Vector4::new(f64::NAN, 0.0, 0.0, 0.0)];
        assert!(setpoints(&nan, &cfg).is_err());
        // No motion: one set-point holding the pose.
        let still = [Vector4::new(1.0, 2.0, 3.0, 4.0)];
        let sp = setpoints(&still, &cfg).unwrap();
        assert_eq!(sp, vec![SetPoint { t_s: 0.0, q: still[0] }]);
    }
}
