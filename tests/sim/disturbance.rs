//! `ccl sim` tests: disturbances on the default 3x3 run, repaired by the tile program.

use super::*;

// ------------------------------------------------------------------------------------------
// Tests: disturbances on the default 3x3 run. Fault ticks come from the undisturbed run.

pub(crate) fn repairs_at_least(run: &Run, j: &Value, n: u64) -> TestResult {
    check(j["repairs"].as_u64().unwrap_or(0) >= n, run, &format!("expected at least {n} repairs"))
}

pub(crate) fn removed_exactly(run: &Run, j: &Value, n: u64) -> TestResult {
    check(j["resources_removed"].as_u64() == Some(n), run, &format!("expected {n} resources removed"))
}

/// A node removed from the back-left tile after it became Floor Complete, while tile (1,0)
/// builds: tile 0 becomes Repairer, the tiles in front of it Emergency Passers.
pub(crate) fn remove_from_fc_tile() -> TestResult {
    let b = baseline()?;
    let t0 = job_tick(&b.events, 0, "FC")?;
    let t3 = job_tick(&b.events, 3, "FC")?;
    let at = t0 + (t3 - t0) / 4;
    let (run, j, evs) = scenario(&[format!("remove:{at}:0,0:1")], &[])?;
    removed_exactly(&run, &j, 1)?;
    repairs_at_least(&run, &j, 1)?;
    let removed = first(&evs, "fault_remove", |e| e.kind == "fault_remove")?;
    check(jobs_after(&evs, 0, removed).iter().any(|s| s == "R"), &run, "tile 0 never became Repairer")?;
    for id in [3, 6] {
        check(jobs_after(&evs, id, removed).iter().any(|s| s == "EP"), &run, &format!("tile {id} never became EP"))?;
    }
    Ok(())
}

/// Two trusses removed in column 0 while its front tile builds: first from tile (1,0), then,
/// during that repair, from tile (0,0), whose repair takes precedence (tile 3 turns EP).
pub(crate) fn two_removals_in_one_column() -> TestResult {
    let b = baseline()?;
    let t3 = job_tick(&b.events, 3, "FC")?;
    let t6 = job_tick(&b.events, 6, "FC")?;
    let a = t3 + ((t6 - t3) / 10).max(1);
    let c = a + ((t6 - t3) / 20).max(1);
    let (run, j, evs) = scenario(&[format!("remove:{a}:1,0:10"), format!("remove:{c}:0,0:2")], &[])?;
    removed_exactly(&run, &j, 2)?;
    repairs_at_least(&run, &j, 2)?;
    let first_removal = first(&evs, "fault_remove", |e| e.kind == "fault_remove")?;
    let jobs3 = jobs_after(&evs, 3, first_removal);
    check(jobs3.iter().any(|s| s == "R"), &run, "tile 3 never became Repairer")?;
    check(jobs3.iter().any(|s| s == "EP"), &run, "tile 3 never became EP for tile 0's repair")?;
    check(jobs_after(&evs, 0, first_removal).iter().any(|s| s == "R"), &run, "tile 0 never became Repairer")?;
    Ok(())
}

/// A truss removed from the Builder (0,0) before it finished: repaired once it is FC.
pub(crate) fn removal_during_building() -> TestResult {
    let b = baseline()?;
    let p2 = first(&b.events, "tile 0 places position 2", |e| {
        e.tile == Some(0) && e.kind == "place" && e.detail.split(' ').nth(1) == Some("2")
    })?;
    let t0 = job_tick(&b.events, 0, "FC")?;
    let at = p2 + ((t0 - p2) / 2).max(1);
    let (run, j, evs) = scenario(&[format!("remove:{at}:0,0:2")], &[])?;
    removed_exactly(&run, &j, 1)?;
    repairs_at_least(&run, &j, 1)?;
    let removed = first(&evs, "fault_remove", |e| e.kind == "fault_remove")?;
    let fc = job_tick(&evs, 0, "FC")?;
    check(removed < fc, &run, &format!("the removal (tick {removed}) was not during building (FC at {fc})"))
}

/// A resource dropped by a Passer's arm on its way: the front tile takes another.
pub(crate) fn dropped_resource() -> TestResult {
    let b = baseline()?;
    let at = first(&b.events, "tile 6 passes A to 3", |e| {
        e.tile == Some(6) && e.kind == "pass" && e.detail.starts_with("A to 3")
    })?;
    let (run, j, evs) = scenario(&[format!("drop:{at}:1,0:A")], &[])?;
    check(j["resources_dropped"].as_u64() == Some(1), &run, "expected exactly one resource dropped")?;
    check(count(&evs, "fault_drop") == 1, &run, "expected one fault_drop event")?;
    check(
        j["resources_taken"].as_u64() == j["resources_placed"].as_u64().map(|p| p + 1),
        &run,
        "expected one resource taken more than placed (the dropped one)",
    )
}

/// 2% of the backbone frames lost: the periodic status messages carry the protocol through.
pub(crate) fn frame_loss() -> TestResult {
    let (run, j, _) = scenario(&["frame-loss:0.02".into()], &["--seed", "7"])?;
    let lost = j["buses"][0]["lost"].as_u64().unwrap_or(0);
    check(j["buses"][0]["bus"] == "backbone", &run, "buses[0] is not the backbone")?;
    check(lost > 0, &run, "frame loss 2% lost no frame")?;
    let frames = j["backbone_frames"].as_u64().unwrap_or(1);
    check(lost * 10 < frames, &run, &format!("lost {lost} of {frames} frames: far more than 2%"))
}

/// The runtime of the Builder (1,0) restarts in the middle of its work.
pub(crate) fn restart_builder() -> TestResult {
    let b = baseline()?;
    let s = job_tick(&b.events, 3, "B")?;
    let e = job_tick(&b.events, 3, "FC")?;
    let (run, _, evs) = scenario(&[format!("restart:{}:1,0", (s + e) / 2)], &[])?;
    check(count(&evs, "fault_restart") == 1, &run, "expected one fault_restart event")
}

/// The runtime of a front tile (2,1) restarts while it feeds its column's Builder (1,1): it
/// must get its books (what it had taken) back from the tile behind.
pub(crate) fn restart_front_tile() -> TestResult {
    let b = baseline()?;
    let s = job_tick(&b.events, 4, "B")?;
    let e = job_tick(&b.events, 4, "FC")?;
    let (run, _, evs) = scenario(&[format!("restart:{}:2,1", (s + e) / 2)], &[])?;
    check(count(&evs, "fault_restart") == 1, &run, "expected one fault_restart event")
}

/// Restarts of a Floor Complete back tile (0,2) while its column builds, and of tile (1,1)
/// while the elevators lift: each must recover its role from its sensors and the bus.
pub(crate) fn restart_fc_tile_and_during_lift() -> TestResult {
    let b = baseline()?;
    let t2 = job_tick(&b.events, 2, "FC")?;
    let t5 = job_tick(&b.events, 5, "FC")?;
    let lift = first(&b.events, "lift", |e| e.kind == "lift")?;
    let lifted = first(&b.events, "lifted", |e| e.kind == "lifted")?;
    let (run, _, evs) =
        scenario(&[format!("restart:{}:0,2", (t2 + t5) / 2), format!("restart:{}:1,1", (lift + lifted) / 2)], &[])?;
    check(count(&evs, "fault_restart") == 2, &run, "expected two fault_restart events")
}

/// Arm faults: the front tile's arm during a take, the Builder's arm during a placement, and
/// a receiving arm during a pass (abandoned on both sides).
pub(crate) fn arm_faults() -> TestResult {
    let b = baseline()?;
    let take = first(&b.events, "tile 6 takes with A", |e| {
        e.tile == Some(6) && e.kind == "take" && e.detail.starts_with("A ")
    })?;
    let place = first(&b.events, "tile 0 places with C", |e| {
        e.tile == Some(0) && e.kind == "place" && e.detail.starts_with("C ")
    })?;
    let pass = first(&b.events, "tile 6 passes B to 3", |e| {
        e.tile == Some(6) && e.kind == "pass" && e.detail.starts_with("B to 3")
    })?;
    let (run, _, evs) = scenario(
        &[
            format!("arm:{}:2,0:A:300", take.saturating_sub(5)),
            format!("arm:{}:0,0:C:250", place.saturating_sub(5)),
            format!("arm:{}:1,0:B:200", pass.saturating_sub(5)),
        ],
        &[],
    )?;
    check(count(&evs, "fault_arm") == 3, &run, "expected three fault_arm events")?;
    check(count(&evs, "arm_recovered") == 3, &run, "expected three arm_recovered events")
}

/// The reproductions of issue 15, each of which used to stall: a restart of the front tile
/// (2,0) while it feeds (it forgot its books and took a resource of the wrong kind), a drop
/// under 10% frame loss (the one DROPPED message was lost), and a node removed from plaza's
/// tile (3,0) while the front tile (4,0), the column's Builder, holds a truss that needs it
/// (the truss goes back into the feeder, the node comes through, the truss comes back).
pub(crate) fn issue15_front_tile_restart() -> TestResult {
    let (run, _, evs) = scenario(&["restart:2500:2,0".into()], &[])?;
    check(count(&evs, "fault_restart") == 1, &run, "expected one fault_restart event")
}

pub(crate) fn issue15_drop_under_frame_loss() -> TestResult {
    let (run, j, _) = scenario(&["drop:3000:1,1:A".into(), "frame-loss:0.1".into()], &["--seed", "10"])?;
    check(j["resources_dropped"].as_u64() == Some(1), &run, "expected exactly one resource dropped")
}

pub(crate) fn issue15_removal_under_a_held_truss() -> TestResult {
    let (run, j, _) = scenario(&["remove:6000:4,0:1".into()], &["--structure", "programs/structures/plaza.grs"])?;
    removed_exactly(&run, &j, 1)?;
    repairs_at_least(&run, &j, 1)
}

/// A node removed from the tile that asked first for the first floor's lift, in the tick it
/// asked, under 30% frame loss (the other tiles ask a tick or two later): the tile withdraws
/// its request, repairs, and asks again. (It once went up missing the node.)
pub(crate) fn removal_after_the_lift_request() -> TestResult {
    let (run, _, evs) = scenario(&["frame-loss:0.3".into()], &["--seed", "1"])?;
    let ask = evs
        .iter()
        .find(|e| e.kind == "lift_request" && e.detail == "floor 0")
        .ok_or_else(|| run.fail("no lift request for floor 0"))?;
    let (at, tile) = (ask.tick, ask.tile.unwrap_or(0));
    let lift = first(&evs, "lift", |e| e.kind == "lift")?;
    check(at < lift, &run, &format!("tile {tile} asked at tick {at}, in the lift's own tick: no window to test"))?;
    // A node this tile placed on floor 0 (nodes are what every SSR has).
    let pos = evs
        .iter()
        .filter(|e| e.tile == Some(tile) && e.kind == "place" && e.tick < at && e.detail.contains("node("))
        .find_map(|e| e.detail.split(' ').nth(1).map(str::to_string))
        .ok_or_else(|| run.fail(&format!("tile {tile} placed no node before it asked for the lift")))?;
    let (r, c) = (tile / 3, tile % 3);
    let (run, j, evs) = scenario(&[format!("remove:{at}:{r},{c}:{pos}"), "frame-loss:0.3".into()], &["--seed", "1"])?;
    removed_exactly(&run, &j, 1)?;
    repairs_at_least(&run, &j, 1)?;
    let cancelled = first(&evs, "lift_cancel", |e| e.kind == "lift_cancel" && e.tile == Some(tile))?;
    let lift = first(&evs, "lift", |e| e.kind == "lift")?;
    check(at <= cancelled && cancelled < lift, &run, "the request was not withdrawn before the lift")
}

/// Node 3 of the Builder (0,0) removed right after the front tile (2,0) took the truss that
/// follows it in arm column B: the repair needs a node through that column, so the column
/// sends the truss back into the feeder (put_back), the node comes through, and the package
/// resumes.
pub(crate) fn repair_clears_its_arm_column() -> TestResult {
    let b = baseline()?;
    let taken = first(&b.events, "tile 6 takes a truss with B", |e| {
        e.tile == Some(6) && e.kind == "take" && e.detail == "B truss"
    })?;
    let (run, j, evs) = scenario(&[format!("remove:{}:0,0:3", taken + 1)], &[])?;
    removed_exactly(&run, &j, 1)?;
    repairs_at_least(&run, &j, 1)?;
    check(count(&evs, "put_back") >= 1, &run, "expected arm column B to send its truss back")?;
    check(j["resources_returned"].as_u64() == Some(count(&evs, "put_back") as u64), &run, "put-backs miscounted")
}
