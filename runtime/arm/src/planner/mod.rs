//! Torque-minimising joint-space path planning.
//!
//! Cost of a path = `integral sum(tau^2) ds`, `ds` = the largest joint change of each step in
//! degrees (issue 8), in N^2 m^2 deg. The planner:
//!
//! 1. checks both endpoints (finite, inside the joint range, under the torque limit);
//! 2. runs Dijkstra over a coarse grid (default 6 deg) of the three pitch joints, the only
//!    joints that carry torque (module `grid`); nodes whose torque could let an edge exceed the
//!    limit are removed (`TorqueField::chord_margin`);
//! 3. re-runs Dijkstra on a fine grid (spacing = the step bound, 2 deg) restricted to a tube
//!    around the coarse path, widening the tube and finally searching the whole fine grid if
//!    the tube does not connect;
//! 4. refines the fine path by coordinate descent on its waypoints (module `smooth`);
//! 5. schedules the yaw along it at no extra cost where possible (module `yaw`);
//! 6. verifies the result (joint range, steps, torque sampled every 0.1 deg) and compares it
//!    with the straight joint-space path, returning the cheaper feasible one.
//!
//! Every step of the result is at most `max_step_deg` in every joint and its endpoints are
//! exactly the requested configurations.

mod cache;
mod grid;
pub mod path;
mod smooth;
mod yaw;

pub use cache::PlanCache;
pub use path::{SAMPLE_DEG, linear_path, path_cost, path_max_torque, step_length};

use nalgebra::{Vector3, Vector4};
use serde::{Deserialize, Serialize};

use crate::config::{ArmModel, Payload};
use crate::error::{ArmError, finite};
use crate::kinematics::check_torque;
use crate::kinematics::statics::TorqueField;
use grid::{Grid, Region, search};
use path::{pitch, verify};
use smooth::{Bounds, smooth};

/// Tuning of the planner. `Default` is the quality setting; [`PlannerOptions::fast`] trades a
/// few percent of path cost for speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannerOptions {
    /// Largest change of any joint per path step, degrees (issue 8: 2). Also the fine grid's
    /// spacing.
    pub max_step_deg: f64,
    /// Spacing of the coarse grid searched first, degrees.
    pub coarse_step_deg: f64,
    /// Half-width of the tube around the coarse path that the fine search explores, degrees.
    pub tube_radius_deg: f64,
    /// Sweeps of waypoint refinement per nudge size (0 disables refinement).
    pub smoothing_passes: usize,
    /// Whether to search the whole fine grid when the coarse grid or the tube finds no path.
    /// Off, an impossible plan fails in milliseconds but a feasible path through a passage
    /// narrower than the coarse grid can be missed.
    pub full_search_fallback: bool,
}

impl Default for PlannerOptions {
    fn default() -> Self {
        PlannerOptions {
            max_step_deg: 2.0,
            coarse_step_deg: 6.0,
            tube_radius_deg: 6.0,
            smoothing_passes: 30,
            full_search_fallback: true,
        }
    }
}

impl PlannerOptions {
    /// A cheaper setting for bulk use (every Pass and Place of a long simulation): a 10 deg
    /// coarse grid, a narrow tube, fewer refinement sweeps and no whole-grid fallback.
    pub fn fast() -> Self {
        PlannerOptions {
            max_step_deg: 2.0,
            coarse_step_deg: 10.0,
            tube_radius_deg: 4.0,
            smoothing_passes: 4,
            full_search_fallback: false,
        }
    }

    /// Checks that the steps are positive and finite and the coarse grid is not finer than
    /// the fine one.
    pub fn validate(&self) -> Result<(), ArmError> {
        for (what, v) in [
            ("max step", self.max_step_deg),
            ("coarse step", self.coarse_step_deg),
            ("tube radius", self.tube_radius_deg),
        ] {
            if finite(what, v)? <= 0.0 {
                return Err(ArmError::InvalidConfig(format!("{what} must be positive")));
            }
        }
        if self.coarse_step_deg < self.max_step_deg {
            return Err(ArmError::InvalidConfig("the coarse step must not be smaller than the max step".into()));
        }
        Ok(())
    }
}

/// How a [`Plan`]'s path was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PlanMethod {
    /// Start and goal are the same configuration.
    Trivial,
    /// The straight joint-space path was feasible and at least as cheap as the searched one.
    Linear,
    /// Grid search and refinement.
    Searched,
}

/// A planned motion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Joint configurations (degrees) from exactly the start to exactly the goal, each step at
    /// most `max_step_deg` in every joint.
    pub path: Vec<Vector4<f64>>,
    /// The path's cost, N^2 m^2 deg.
    pub cost: f64,
    /// Cost of the straight joint-space path between the same endpoints (whether or not it is
    /// feasible), N^2 m^2 deg.
    pub linear_cost: f64,
    /// Largest absolute static torque along the path, N m (sampled every 0.1 deg).
    pub max_torque: f64,
    /// Largest absolute static torque along the straight path, N m.
    pub linear_max_torque: f64,
    /// How the path was obtained.
    pub method: PlanMethod,
}

/// A planner for one arm model; cheap to create (nothing is precomputed) and `Sync`.
/// `Default` is the nominal arm with the default options.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Planner {
    model: ArmModel,
    options: PlannerOptions,
}

impl Planner {
    /// A planner for `model` with `options`, both validated.
    ///
    /// The fine grid (spacing `max_step_deg` over the pitch-joint ranges) may have at most
    /// [`MAX_FINE_NODES`] nodes, which bounds the planner's memory (about 45 bytes a node):
    /// for the nominal 180-degree ranges `max_step_deg` must be at least 1.43.
    pub fn new(model: ArmModel, options: PlannerOptions) -> Result<Self, ArmError> {
        model.validate()?;
        options.validate()?;
        let (lo, hi) = pitch_box(&model);
        let nodes = Grid::new(lo, hi, options.max_step_deg).len();
        if nodes > MAX_FINE_NODES {
            return Err(ArmError::InvalidConfig(format!(
                "a max step of {} deg gives a {nodes}-node grid, more than {MAX_FINE_NODES}",
                options.max_step_deg
            )));
        }
        Ok(Planner { model, options })
    }

    /// The arm model.
    pub fn model(&self) -> &ArmModel {
        &self.model
    }

    /// The options.
    pub fn options(&self) -> &PlannerOptions {
        &self.options
    }

    /// Plans a motion from `from` to `to` (degrees) carrying `payload`.
    ///
    /// Errors: [`ArmError::NotFinite`] / [`ArmError::JointOutOfRange`] for a bad endpoint,
    /// [`ArmError::TorqueLimit`] if an endpoint itself needs more than the torque limit, and
    /// [`ArmError::NoPath`] if no feasible path was found.
    pub fn plan(&self, from: &Vector4<f64>, to: &Vector4<f64>, payload: Payload) -> Result<Plan, ArmError> {
        let m = &self.model;
        let opt = &self.options;
        m.check_joints(from)?;
        m.check_joints(to)?;
        check_torque(m, from, payload, "start")?;
        check_torque(m, to, payload, "goal")?;
        let field = TorqueField::new(m, payload);
        let linear = linear_path(from, to, opt.max_step_deg);
        let linear_cost = path_cost(m, &linear, payload);
        let linear_max = path_max_torque(m, &linear, payload);
        let linear_ok = linear_max <= m.torque_limit_nm;
        let plan_of = |path: Vec<Vector4<f64>>, max_torque: f64, method| Plan {
            cost: path_cost(m, &path, payload),
            path,
            linear_cost,
            max_torque,
            linear_max_torque: linear_max,
            method,
        };
        if step_length(from, to) == 0.0 {
            return Ok(plan_of(vec![*from], linear_max, PlanMethod::Trivial));
        }
        let searched = self.search_pitch(&field, &pitch(from), &pitch(to)).and_then(|p| {
            let mut path = yaw::schedule_yaw(&field, &p, from[0], to[0], opt.max_step_deg);
            // The search ends at exactly these values; assigning them documents the promise.
            *path.first_mut()? = *from;
            *path.last_mut()? = *to;
            let worst = verify(m, &field, &path, opt.max_step_deg).ok()?;
            Some((path_cost(m, &path, payload), path, worst))
        });
        match searched {
            Some((cost, path, worst)) if !linear_ok || cost < linear_cost => {
                Ok(plan_of(path, worst, PlanMethod::Searched))
            }
            _ if linear_ok => Ok(plan_of(linear, linear_max, PlanMethod::Linear)),
            _ => Err(ArmError::NoPath { from: (*from).into(), to: (*to).into() }),
        }
    }

    /// Coarse search, fine tube search (with fallbacks) and refinement on the pitch joints.
    fn search_pitch(
        &self,
        field: &TorqueField,
        start: &Vector3<f64>,
        goal: &Vector3<f64>,
    ) -> Option<Vec<Vector3<f64>>> {
        let m = &self.model;
        let opt = &self.options;
        let limit = m.torque_limit_nm;
        let (lo, hi) = pitch_box(m);
        if path::pitch_step(start, goal) == 0.0 {
            return Some(vec![*start]);
        }
        let coarse = Grid::new(lo, hi, opt.coarse_step_deg);
        let coarse_limit = limit - field.chord_margin(coarse.max_spacing());
        let coarse_path = search(&coarse, &Region::full(&coarse, field, coarse_limit), field, limit, start, goal);
        let fine = Grid::new(lo, hi, opt.max_step_deg);
        // Refinement may stretch steps up to the full step bound, which is at least the grid
        // spacing, so the margin is taken for the bound.
        let inner = limit - field.chord_margin(opt.max_step_deg.max(fine.max_spacing()));
        let mut found = coarse_path.and_then(|cp| {
            [opt.tube_radius_deg, 2.0 * opt.tube_radius_deg].into_iter().find_map(|radius| {
                let region = Region::tube(&fine, field, inner, &cp, radius);
                search(&fine, &region, field, limit, start, goal)
            })
        });
        if found.is_none() && opt.full_search_fallback {
            found = search(&fine, &Region::full(&fine, field, inner), field, limit, start, goal);
        }
        let mut path = found?;
        let bounds = Bounds { min: lo, max: hi, max_step: opt.max_step_deg, limit, inner_limit: inner };
        smooth(field, &bounds, &mut path, opt.smoothing_passes);
        Some(path)
    }
}

/// Largest fine grid a [`Planner`] accepts, nodes.
pub const MAX_FINE_NODES: usize = 2_100_000;

/// Lower and upper limits of the pitch joints.
fn pitch_box(m: &ArmModel) -> (Vector3<f64>, Vector3<f64>) {
    (
        Vector3::new(m.joint_min_deg[1], m.joint_min_deg[2], m.joint_min_deg[3]),
        Vector3::new(m.joint_max_deg[1], m.joint_max_deg[2], m.joint_max_deg[3]),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trivial_and_tiny_moves() {
        let p = Planner::default();
        let q = Vector4::new(10.0, 30.0, -60.0, -20.0);
        let plan = p.plan(&q, &q, Payload::Node).unwrap();
        assert_eq!(plan.method, PlanMethod::Trivial);
        assert_eq!(plan.path, vec![q]);
        assert_eq!(plan.cost, 0.0);
        let r = q + Vector4::new(0.5, -0.3, 0.2, 0.1);
        let plan = p.plan(&q, &r, Payload::Node).unwrap();
        assert_eq!(plan.path.first(), Some(&q));
        assert_eq!(plan.path.last(), Some(&r));
        assert!(plan.cost <= plan.linear_cost);
    }

    #[test]
    fn endpoint_errors() {
        let p = Planner::default();
        let ok = Vector4::new(0.0, 60.0, -120.0, -30.0);
        let e = p.plan(&ok, &Vector4::new(0.0, 0.0, 0.0, 0.0), Payload::Truss).unwrap_err();
        assert!(matches!(e, ArmError::TorqueLimit { which: "goal", .. }), "{e}");
        let e = p.plan(&Vector4::new(0.0, 95.0, 0.0, 0.0), &ok, Payload::None).unwrap_err();
        assert!(matches!(e, ArmError::JointOutOfRange { joint: 2, .. }), "{e}");
        let e = p.plan(&ok, &Vector4::new(0.0, f64::NAN, 0.0, 0.0), Payload::None).unwrap_err();
        assert!(matches!(e, ArmError::NotFinite { .. }), "{e}");
    }

    #[test]
    fn disconnected_space_is_no_path() {
        // With a truss and a 0.15 N m limit, both the arm straight up (0, 90, 0, 0) and
        // straight down (0, -90, 0, 0) need no torque, but any path between them passes a
        // horizontal upper arm (p1 = 0), where tau2 = a + tau3 >= a - |tau3| and |tau3| <= 0.15
        // give tau2 >= 0.377685 - 0.15 = 0.2277 > 0.15 (a = 9.81*0.1*(0.075+0.15+0.08+0.08)).
        let m = ArmModel { torque_limit_nm: 0.15, ..ArmModel::default() };
        let a = Vector4::new(0.0, 90.0, 0.0, 0.0);
        let b = Vector4::new(0.0, -90.0, 0.0, 0.0);
        for opts in [PlannerOptions::fast(), PlannerOptions::default()] {
            let p = Planner::new(m.clone(), opts).unwrap();
            let e = p.plan(&a, &b, Payload::Truss).unwrap_err();
            assert!(matches!(e, ArmError::NoPath { .. }), "{e}");
            assert!(e.to_string().contains("no path"), "{e}");
        }
    }

    #[test]
    fn options_are_validated() {
        for o in [
            PlannerOptions { max_step_deg: 0.0, ..PlannerOptions::default() },
            PlannerOptions { coarse_step_deg: f64::NAN, ..PlannerOptions::default() },
            PlannerOptions { coarse_step_deg: 1.0, ..PlannerOptions::default() },
            // 0.5-degree steps: 361^3 = 47 million nodes, too much memory.
            PlannerOptions { max_step_deg: 0.5, coarse_step_deg: 6.0, ..PlannerOptions::default() },
            PlannerOptions { max_step_deg: 1e-300, coarse_step_deg: 6.0, ..PlannerOptions::default() },
        ] {
            assert!(Planner::new(ArmModel::default(), o).is_err());
        }
    }
}
