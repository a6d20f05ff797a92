//! Dijkstra search over a regular grid of pitch-joint configurations `(q2, q3, q4)`.
//!
//! Nodes are 26-connected, so a grid path between two nodes is exactly as long as their
//! Chebyshev distance: the grid adds no metric error to the "largest joint change" path length,
//! only sampling error in the torque field. A search runs over a [`Region`] of the grid (all
//! of it for the coarse pass, a tube around the coarse path for the fine pass); the real start
//! and goal, which are generally not grid nodes, are joined to nearby nodes by short
//! straight segments.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use nalgebra::Vector3;

use super::path::{pitch_step, segment_max_torque, simpson};
use crate::kinematics::statics::TorqueField;

/// A regular grid over a box of pitch configurations (degrees).
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    min: Vector3<f64>,
    step: Vector3<f64>,
    n: [usize; 3],
}

impl Grid {
    /// A grid covering `min..=max` on each axis with spacing at most `max_spacing` (the span is
    /// cut into the fewest equal cells that satisfy it, so the box corners are nodes).
    pub(crate) fn new(min: Vector3<f64>, max: Vector3<f64>, max_spacing: f64) -> Grid {
        let mut step = Vector3::zeros();
        let mut n = [0; 3];
        for k in 0..3 {
            let span = max[k] - min[k];
            // The clamp keeps absurd spacings from overflowing; the planner rejects such grids
            // by size before using them.
            let cells = (span / max_spacing).ceil().clamp(1.0, 1e6) as usize;
            step[k] = span / cells as f64;
            n[k] = cells + 1;
        }
        Grid { min, step, n }
    }

    /// Number of nodes.
    pub(crate) fn len(&self) -> usize {
        self.n[0].saturating_mul(self.n[1]).saturating_mul(self.n[2])
    }

    /// Largest spacing over the three axes, degrees.
    pub(crate) fn max_spacing(&self) -> f64 {
        self.step.max()
    }

    fn index(&self, c: [usize; 3]) -> usize {
        c[0] + self.n[0] * (c[1] + self.n[1] * c[2])
    }

    fn coords(&self, i: usize) -> [usize; 3] {
        [i % self.n[0], (i / self.n[0]) % self.n[1], i / (self.n[0] * self.n[1])]
    }

    /// The configuration at node `i`.
    pub(crate) fn point(&self, i: usize) -> Vector3<f64> {
        let c = self.coords(i);
        Vector3::new(
            self.min.x + c[0] as f64 * self.step.x,
            self.min.y + c[1] as f64 * self.step.y,
            self.min.z + c[2] as f64 * self.step.z,
        )
    }

    /// Indices of every node within `radius` degrees of `p` on every axis.
    pub(crate) fn nodes_near(&self, p: &Vector3<f64>, radius: f64) -> Vec<usize> {
        let mut lo = [0usize; 3];
        let mut hi = [0usize; 3];
        for k in 0..3 {
            let top = (self.n[k] - 1) as f64;
            // The 1e-9 slack keeps nodes exactly at the radius despite rounding.
            let a = ((p[k] - radius - self.min[k]) / self.step[k] - 1e-9).ceil();
            let b = ((p[k] + radius - self.min[k]) / self.step[k] + 1e-9).floor();
            if a.is_nan() || b.is_nan() || a > b || b < 0.0 || a > top {
                return Vec::new();
            }
            lo[k] = a.clamp(0.0, top) as usize;
            hi[k] = b.clamp(0.0, top) as usize;
        }
        let mut out = Vec::new();
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    out.push(self.index([x, y, z]));
                }
            }
        }
        out
    }
}

/// Marks "not in the region" in [`Region::local`].
const ABSENT: u32 = u32::MAX;

/// A subset of a grid's nodes with their torque data, numbered densely for the search.
pub(crate) struct Region {
    /// Grid index of each region node.
    nodes: Vec<usize>,
    /// Region number of each grid node, or [`ABSENT`].
    local: Vec<u32>,
    /// Cost density `sum(tau^2)` at each region node.
    density: Vec<f64>,
    /// Whether each node keeps every torque under `limit - margin`, so any edge between two
    /// such nodes stays under the limit (see `TorqueField::chord_margin`).
    ok: Vec<bool>,
}

impl Region {
    fn empty(grid: &Grid) -> Region {
        Region { nodes: Vec::new(), local: vec![ABSENT; grid.len()], density: Vec::new(), ok: Vec::new() }
    }

    fn add(&mut self, grid: &Grid, field: &TorqueField, inner_limit: f64, i: usize) {
        if self.local[i] != ABSENT {
            return;
        }
        let p = grid.point(i);
        self.local[i] = self.nodes.len() as u32;
        self.nodes.push(i);
        self.density.push(field.cost_density(&p));
        self.ok.push(field.max_abs(&p) <= inner_limit);
    }

    /// Every node of the grid.
    pub(crate) fn full(grid: &Grid, field: &TorqueField, inner_limit: f64) -> Region {
        let mut r = Region::empty(grid);
        for i in 0..grid.len() {
            r.add(grid, field, inner_limit, i);
        }
        r
    }

    /// The nodes within `radius` degrees (every axis) of any of `centres`.
    pub(crate) fn tube(
        grid: &Grid,
        field: &TorqueField,
        inner_limit: f64,
        centres: &[Vector3<f64>],
        radius: f64,
    ) -> Region {
        let mut r = Region::empty(grid);
        for c in centres {
            for i in grid.nodes_near(c, radius) {
                r.add(grid, field, inner_limit, i);
            }
        }
        r
    }

    /// Number of nodes in the region.
    pub(crate) fn len(&self) -> usize {
        self.nodes.len()
    }
}

/// A heap entry ordered by smallest cost first.
#[derive(PartialEq)]
struct Entry(f64, u32);

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then_with(|| other.1.cmp(&self.1))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Sentinel predecessor: the node was reached directly from the start.
const FROM_START: u32 = u32::MAX - 1;

/// The cheapest path from `start` to `goal` through `region`, as pitch configurations beginning
/// with `start` and ending with `goal`, or `None` if the region does not connect them.
///
/// Edge costs use the trapezoid rule on the node densities (the final path is re-costed with
/// Simpson's rule). Start and goal join the region nodes within one grid spacing whose
/// connecting segment stays under `limit` when sampled.
pub(crate) fn search(
    grid: &Grid,
    region: &Region,
    field: &TorqueField,
    limit: f64,
    start: &Vector3<f64>,
    goal: &Vector3<f64>,
) -> Option<Vec<Vector3<f64>>> {
    let n = region.len();
    let goal_id = n as u32;
    let mut dist = vec![f64::INFINITY; n + 1];
    let mut prev = vec![ABSENT; n + 1];
    let mut goal_edge = vec![f64::INFINITY; n];
    let mut heap = BinaryHeap::new();
    let reach = grid.max_spacing();
    let link = |p: &Vector3<f64>, i: usize| -> Option<(u32, f64)> {
        let l = region.local[i];
        if l == ABSENT || !region.ok[l as usize] {
            return None;
        }
        let q = grid.point(i);
        (segment_max_torque(field, p, &q) <= limit).then(|| (l, simpson(field, p, &q, pitch_step(p, &q))))
    };
    for i in grid.nodes_near(start, reach) {
        if let Some((l, c)) = link(start, i)
            && c < dist[l as usize]
        {
            dist[l as usize] = c;
            prev[l as usize] = FROM_START;
            heap.push(Entry(c, l));
        }
    }
    for i in grid.nodes_near(goal, reach) {
        if let Some((l, c)) = link(goal, i) {
            goal_edge[l as usize] = c;
        }
    }
    let offsets = neighbour_offsets(grid);
    while let Some(Entry(d, u)) = heap.pop() {
        if u == goal_id {
            break;
        }
        let ui = u as usize;
        if d > dist[ui] {
            continue;
        }
        if goal_edge[ui].is_finite() && d + goal_edge[ui] < dist[n] {
            dist[n] = d + goal_edge[ui];
            prev[n] = u;
            heap.push(Entry(dist[n], goal_id));
        }
        let gi = region.nodes[ui];
        let c = grid.coords(gi);
        for &(dx, dy, dz, len) in &offsets {
            let (Some(x), Some(y), Some(z)) =
                (shift(c[0], dx, grid.n[0]), shift(c[1], dy, grid.n[1]), shift(c[2], dz, grid.n[2]))
            else {
                continue;
            };
            let v = region.local[grid.index([x, y, z])];
            if v == ABSENT || !region.ok[v as usize] {
                continue;
            }
            let vi = v as usize;
            let nd = d + len * 0.5 * (region.density[ui] + region.density[vi]);
            if nd < dist[vi] {
                dist[vi] = nd;
                prev[vi] = u;
                heap.push(Entry(nd, v));
            }
        }
    }
    if prev[n] == ABSENT {
        return None;
    }
    let mut rev = vec![*goal];
    let mut cur = prev[n];
    // Each predecessor has a strictly smaller Dijkstra label, so this walk ends; the bound
    // guards against a logic error turning into an endless loop.
    for _ in 0..=n {
        if cur == FROM_START {
            rev.push(*start);
            rev.reverse();
            return Some(rev);
        }
        rev.push(grid.point(region.nodes[cur as usize]));
        cur = prev[cur as usize];
    }
    None
}

/// `c + d` if it stays inside `0..n`.
fn shift(c: usize, d: i32, n: usize) -> Option<usize> {
    let v = c as i64 + d as i64;
    (v >= 0 && (v as usize) < n).then_some(v as usize)
}

/// The 26 neighbour offsets with their Chebyshev lengths in degrees.
fn neighbour_offsets(grid: &Grid) -> Vec<(i32, i32, i32, f64)> {
    let mut out = Vec::with_capacity(26);
    for dz in -1..=1 {
        for dy in -1..=1 {
            for dx in -1..=1 {
                if (dx, dy, dz) == (0, 0, 0) {
                    continue;
                }
                let len = [
                    (dx != 0) as u8 as f64 * grid.step.x,
                    (dy != 0) as u8 as f64 * grid.step.y,
                    (dz != 0) as u8 as f64 * grid.step.z,
                ]
                .into_iter()
                .fold(0.0, f64::max);
                out.push((dx, dy, dz, len));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{ArmModel, Payload};

    #[test]
    fn grid_covers_the_box_with_bounded_spacing() {
        let g = Grid::new(Vector3::new(-90.0, -150.0, -90.0), Vector3::new(90.0, 30.0, 90.0), 2.0);
        assert_eq!(g.len(), 91 * 91 * 91);
        assert_eq!(g.point(0), Vector3::new(-90.0, -150.0, -90.0));
        assert_eq!(g.point(g.len() - 1), Vector3::new(90.0, 30.0, 90.0));
        let near = g.nodes_near(&Vector3::new(0.5, 0.0, 89.5), 2.0);
        // x in {0, 2} (-1.5..2.5), y in {-2, 0, 2}, z in {88, 90}: 2*3*2 nodes.
        assert_eq!(near.len(), 12);
        assert!(g.nodes_near(&Vector3::new(500.0, 0.0, 0.0), 2.0).is_empty());
    }

    #[test]
    fn search_finds_the_free_straight_line_in_an_unloaded_field() {
        // With zero gravity every path costs 0, so any path is optimal; it must connect the
        // exact endpoints with grid-sized steps.
        let m = ArmModel { gravity_m_s2: 0.0, ..ArmModel::default() };
        let f = TorqueField::new(&m, Payload::None);
        let g = Grid::new(Vector3::new(-90.0, -150.0, -90.0), Vector3::new(90.0, 30.0, 90.0), 6.0);
        let r = Region::full(&g, &f, m.torque_limit_nm);
        let s = Vector3::new(1.0, -101.0, 3.0);
        let e = Vector3::new(40.0, -20.0, -50.0);
        let p = search(&g, &r, &f, m.torque_limit_nm, &s, &e).unwrap();
        assert_eq!(p.first(), Some(&s));
        assert_eq!(p.last(), Some(&e));
        assert!(p.windows(2).all(|w| pitch_step(&w[0], &w[1]) <= 6.0 + 1e-9));
    }

    #[test]
    fn search_reports_disconnection() {
        // A limit below the goal's torque blocks every node near it.
        let m = ArmModel::default();
        let f = TorqueField::new(&m, Payload::Truss);
        let g = Grid::new(Vector3::new(-90.0, -150.0, -90.0), Vector3::new(90.0, 30.0, 90.0), 6.0);
        let r = Region::full(&g, &f, 0.2);
        let s = Vector3::new(90.0, 0.0, 0.0);
        let e = Vector3::new(0.0, 0.0, 0.0);
        assert!(search(&g, &r, &f, 0.2, &s, &e).is_none());
    }
}
