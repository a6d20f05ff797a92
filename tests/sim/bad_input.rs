//! `ccl sim` tests: bad input is refused with a diagnostic, before any tile moves.

use super::*;

// ------------------------------------------------------------------------------------------
// Tests: bad input

pub(crate) struct Bad {
    pub(crate) name: &'static str,
    /// A structure text written to NAME.grs, or None for the default structure.
    grs: Option<&'static str>,
    /// A map text written to NAME.map.
    map: Option<&'static str>,
    /// Extra arguments.
    args: &'static [&'static str],
    /// What the diagnostic must contain; `@` stands for the structure file written, `%` for
    /// the map file.
    needles: &'static [&'static str],
}

pub(crate) const BAD: &[Bad] = &[
    Bad {
        name: "unknown_character",
        grs: Some("testbed 1x1\nfloor\no-o-o\n| x |\no-o-o\n"),
        map: None,
        args: &[],
        needles: &["unknown character 'x'", "@:4:3"],
    },
    Bad {
        name: "node_off_lattice",
        grs: Some("testbed 1x1\nfloor\no-oo-\n|   |\no-o-o\n"),
        map: None,
        args: &[],
        needles: &["a node must be at a lattice point", "@:3:4"],
    },
    Bad {
        name: "htruss_without_end_node",
        grs: Some("testbed 1x1\nfloor\no-o-.\n|   |\no-o-o\n"),
        map: None,
        args: &[],
        needles: &["precondition 2", "horizontal truss htruss(1,0)", "does not end at a node at (2,0)", "@:3:4"],
    },
    Bad {
        name: "vtruss_without_end_node",
        grs: Some("testbed 1x1\nfloor\no-o-o\n|   |\n. o-o\n"),
        map: None,
        args: &[],
        needles: &["precondition 2", "vertical truss vtruss(0,0)", "does not end at a node at (0,1)", "@:4:1"],
    },
    Bad {
        name: "too_few_lines",
        grs: Some("testbed 2x1\nfloor\no-o-o\n|   |\no-o-o\n"),
        map: None,
        args: &[],
        needles: &["floor 1 has 3 drawing lines; a 2x1 testbed needs 5", "@:5:"],
    },
    Bad {
        name: "too_many_lines",
        grs: Some("testbed 1x1\nfloor\no-o-o\n|   |\no-o-o\n|   |\no-o-o\n"),
        map: None,
        args: &[],
        needles: &["expected `floor`", "@:6:1"],
    },
    Bad {
        name: "too_wide",
        grs: Some("testbed 1x1\nfloor\no-o-o-o\n|   |\no-o-o\n"),
        map: None,
        args: &[],
        needles: &["7 characters wide", "allows 5", "@:3:6"],
    },
    Bad {
        name: "missing_testbed_line",
        grs: Some("# no header\nfloor\no-o-o\n|   |\no-o-o\n"),
        map: None,
        args: &[],
        needles: &["expected `testbed ROWSxCOLS`", "@:2:1"],
    },
    Bad { name: "empty_structure", grs: Some(""), map: None, args: &[], needles: &["missing `testbed ROWSxCOLS`"] },
    Bad {
        name: "no_floors",
        grs: Some("testbed 1x1\n"),
        map: None,
        args: &[],
        needles: &["the structure has no floors"],
    },
    Bad {
        name: "bad_testbed_line",
        grs: Some("testbed 0x2\nfloor\n"),
        map: None,
        args: &[],
        needles: &["testbed size 0x2 has no tiles", "@:1:9"],
    },
    Bad {
        name: "testbed_mismatch",
        grs: None,
        map: None,
        args: &["--testbed", "2x2"],
        needles: &["drawn for a 3x3 testbed, bigger than the 2x2 testbed", "programs/structures/default.grs:3:1"],
    },
    Bad {
        name: "map_mismatch",
        grs: Some("testbed 2x2\nfloor\no-o-o . .\n|   |\no-o-o . .\n. . . . .\n. . . . .\n"),
        map: Some("##\n"),
        args: &[],
        needles: &["drawn for a 2x2 testbed, bigger than the 1x2 testbed"],
    },
    Bad {
        name: "map_unknown_character",
        grs: Some("testbed 1x1\nfloor\no-o-o\n|   |\no-o-o\n"),
        map: Some("#x\n"),
        args: &[],
        needles: &["unknown character 'x' in a testbed map", "%:1:2"],
    },
    Bad {
        name: "map_empty",
        grs: Some("testbed 1x1\nfloor\no-o-o\n|   |\no-o-o\n"),
        map: Some(""),
        args: &[],
        needles: &["the testbed map has no tiles", "%:1:1"],
    },
    Bad {
        name: "map_without_tiles",
        grs: Some("testbed 1x1\nfloor\no-o-o\n|   |\no-o-o\n"),
        map: Some("; only dots\n..\n"),
        args: &[],
        needles: &["the testbed map has no tiles"],
    },
    Bad {
        name: "map_hole_in_column",
        grs: Some("testbed 3x1\nfloor\no-o-o\n|   |\no-o-o\n|   |\no-o-o\n|   |\no-o-o\n"),
        map: Some("#\n.\n#\n"),
        args: &[],
        needles: &["precondition 1", "tile (1,0) is missing", "%:1:1"],
    },
    Bad {
        name: "map_column_off_entry_face",
        grs: Some("testbed 2x2\nfloor\no-o-o . .\n|   |\no-o-o . .\n. . . . .\n. . . . .\n"),
        map: Some("##\n#.\n"),
        args: &[],
        needles: &["precondition 1", "column 1 does not reach the entry face"],
    },
    Bad {
        name: "element_over_missing_tile",
        grs: Some("testbed 2x2\nfloor\no-o-o-o-o\n|   |   |\no-o-o-o-o\n|       |\no-o-o-o-o\n"),
        map: Some(".#\n##\n"),
        args: &[],
        needles: &["precondition 2", "node(0,0) on floor 1 is not over any tile", "@:3:1"],
    },
];

pub(crate) fn bad_input(case: &'static Bad) -> TestResult {
    let mut args = Vec::new();
    let (mut grs, mut map) = (String::new(), String::new());
    if let Some(g) = case.grs {
        grs = write_tmp(&format!("{}.grs", case.name), g).display().to_string();
        args.extend(["--structure".to_string(), grs.clone()]);
    }
    if let Some(m) = case.map {
        map = write_tmp(&format!("{}.map", case.name), m).display().to_string();
        args.extend(["--map".to_string(), map.clone()]);
    }
    args.extend(strs(case.args));
    let run = sim(&args);
    let needles: Vec<String> = case.needles.iter().map(|n| n.replace('@', &grs).replace('%', &map)).collect();
    let refs: Vec<&str> = needles.iter().map(String::as_str).collect();
    assert_refused(&run, &refs)
}

/// Bad command-line values: (name, args, what stderr must contain).
pub(crate) const BAD_ARGS: &[(&str, &[&str], &[&str])] = &[
    ("testbed_not_rxc", &["--testbed", "3by3"], &["--testbed", "'3by3' is not ROWSxCOLS"]),
    ("testbed_zero", &["--testbed", "0x3"], &["--testbed", "no tiles"]),
    ("testbed_not_number", &["--testbed", "axb"], &["--testbed", "rows 'a' is not a number"]),
    ("testbed_too_big", &["--testbed", "30x30"], &["--testbed", "more than 511 tiles"]),
    ("fault_unknown_kind", &["--fault", "explode:1"], &["--fault", "unknown kind 'explode'"]),
    ("fault_wrong_fields", &["--fault", "restart:5"], &["--fault", "wrong number of fields"]),
    ("fault_bad_tick", &["--fault", "drop:x:1,1:A"], &["--fault", "tick 'x' is not a number"]),
    ("fault_bad_tile", &["--fault", "remove:10:1:1"], &["--fault", "tile '1' is not R,C"]),
    ("fault_bad_position", &["--fault", "remove:10:1,1:14"], &["--fault", "cradle position 14 is not 1..13"]),
    ("fault_bad_arm", &["--fault", "arm:10:0,0:D:5"], &["--fault", "arm 'D' is not A, B or C"]),
    ("fault_bad_duration", &["--fault", "arm:10:0,0:A:long"], &["--fault", "duration 'long' is not a number"]),
    ("fault_bad_rate", &["--fault", "frame-loss:2"], &["--fault", "rate 2 is not between 0 and 1"]),
    ("fault_rate_not_number", &["--fault", "frame-loss:lots"], &["--fault", "rate 'lots' is not a number"]),
    ("fault_no_such_tile", &["--fault", "restart:5:7,7"], &["no tile (7,7)"]),
    ("hil_no_colon", &["--hil", "1,1"], &["--hil", "expected R,C:arm=URI"]),
    ("hil_bad_row", &["--hil", "x,1:arm=socketcan://can0"], &["--hil", "row 'x' is not a number"]),
    ("hil_bad_inputs", &["--hil", "1,1:inputs=usb:1"], &["--hil", "must be phidget:SERIAL"]),
    ("hil_bad_serial", &["--hil", "1,1:inputs=phidget:abc"], &["--hil", "serial 'abc' is not a number"]),
    ("hil_unknown_part", &["--hil", "1,1:foo=bar"], &["--hil", "unknown part 'foo=bar'"]),
    ("hil_nothing", &["--hil", "1,1:"], &["--hil", "nothing to map"]),
    ("hil_no_such_tile", &["--hil", "9,9:arm=socketcan://can0"], &["no tile (9,9)"]),
    ("missing_structure", &["--structure", "no/such/file.grs"], &["cannot open input 'no/such/file.grs'"]),
    ("missing_map", &["--map", "no/such/file.map"], &["cannot open input 'no/such/file.map'"]),
    ("missing_program", &["--program", "no/such/tile.ccl"], &["--program", "cannot open input 'no/such/tile.ccl'"]),
];

pub(crate) fn bad_arg(args: &'static [&'static str], needles: &'static [&'static str]) -> TestResult {
    let run = sim(&strs(args));
    if needles.iter().any(|n| n.contains("cannot open input")) {
        // A file that cannot be opened is exit status 66, not 65 (bad data).
        check(run.status == 66, &run, "expected exit status 66 (cannot open input)")?;
        check(run.stdout.trim().is_empty(), &run, "expected nothing on stdout (nothing may run)")?;
        for n in needles {
            check(run.stderr.contains(n), &run, &format!("expected the diagnostic to contain {n:?}"))?;
        }
    } else {
        assert_refused(&run, needles)?;
    }
    check(run.stderr.lines().count() == 1, &run, "expected a one-line error")
}

/// A hardware tile whose CAN interface does not exist: one clear line naming it, before the
/// run starts (no progress, no table, no JSON, no event log).
pub(crate) fn hil_missing_interface() -> TestResult {
    let ev = tmp("hil.events.jsonl");
    let run =
        ccl(&strs(&["sim", "--json", "--events", ev.to_str().unwrap(), "--hil", "1,1:arm=socketcan://nosuchcan0"]));
    check(run.status != 0, &run, "expected a non-zero exit status")?;
    check(run.stdout.trim().is_empty(), &run, "expected nothing on stdout")?;
    check(run.stderr.trim().lines().count() == 1, &run, "expected exactly one line on stderr")?;
    check(run.stderr.contains("nosuchcan0"), &run, "the error must name the interface")?;
    check(run.stderr.contains("(1,1)"), &run, "the error must name the tile")?;
    check(!ev.exists(), &run, "an event log was written: the run started")
}
