//! `ccl campaign` end to end, driving the real binary: `gen` writes the sweeps, `run` executes a
//! RUNS file in parallel (a failing run never stops it), `--shard` splits it and `merge` joins
//! the shards into the same results, and the report lists every failed run with its command.
//! The runs use the one-tile and one-row structures, which take a fraction of a second each.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_ccl");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("campaign-tests-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("create the test's temporary directory");
    d.join(name)
}

fn ccl(args: &[&str]) -> Output {
    Command::new(BIN).args(args).current_dir(ROOT).env("NO_COLOR", "1").output().expect("run ccl")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn summary(dir: &Path) -> Value {
    let s = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&s).expect("summary.json is JSON")
}

fn results(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("results.jsonl"))
        .expect("results.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).expect("a results line is JSON"))
        .collect()
}

/// Three runs on the one-tile structure: two faults it recovers from, and one run cut short
/// by its tick limit (a failure the campaign records and goes on).
const RUNS: &str = "\
# a tiny campaign
--structure programs/structures/single.grs --fault restart:300:0,0

--structure programs/structures/single.grs --fault remove:1:0,0:1 --fault frame-loss:0.1 --seed 3
--structure programs/structures/single.grs --max-ticks 50
";

#[test]
fn run_records_every_run_and_reports_the_failures() {
    let runs = tmp("tiny.runs");
    std::fs::write(&runs, RUNS).unwrap();
    let out = tmp("tiny.out");
    let o = ccl(&["campaign", "run", runs.to_str().unwrap(), "--jobs", "2", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "a campaign with a failed run exits 1\n{}", text(&o.stderr));
    let stdout = text(&o.stdout);
    assert!(stdout.starts_with("2 of 3 runs completed"), "{stdout}");
    assert!(stdout.contains("FAILED line 5: tick_limit"), "{stdout}");
    let r = results(&out);
    // One reference run (the structure undisturbed) and the three runs, in line order.
    assert_eq!(r.len(), 4);
    assert_eq!(r[0]["reference"], true);
    assert_eq!(r.iter().skip(1).map(|r| r["line"].as_u64().unwrap()).collect::<Vec<_>>(), vec![2, 4, 5]);
    assert_eq!(r[1]["class"]["class"], "restart");
    assert_eq!(r[2]["class"]["loss"], 0.1);
    assert_eq!(r[3]["summary"]["ending"], "tick_limit");
    let s = summary(&out);
    assert_eq!((s["runs"].as_u64(), s["completed"].as_u64()), (Some(3), Some(2)));
    assert_eq!(s["failed"][0]["command"], "ccl sim --structure programs/structures/single.grs --max-ticks 50");
    let remove = s["groups"].as_array().unwrap().iter().find(|g| g["class"] == "remove").unwrap();
    assert_eq!(remove["repairs"], 1, "the removal's repair latency is recorded");
    assert!(remove["ticks_ratio_median"].as_f64().unwrap() >= 1.0);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains("<table id=\"failed\">") && html.contains("--max-ticks 50"),
        "the report lists the failed run"
    );
    assert!(html.contains("<svg"), "the report has its plots");
    assert_eq!(
        html.matches("http").count(),
        html.matches("http://www.w3.org/2000/svg").count(),
        "only the SVG namespace"
    );
    assert!(!html.contains("<script src") && !html.contains("<link"), "the report fetches nothing");
    check_in_chromium(&out.join("report.html"));
    let o = ccl(&["campaign", "table", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let md = text(&o.stdout);
    assert!(md.starts_with("2 of 3 runs completed"), "{md}");
    assert!(md.contains("| remove | 10% | 1 | 1 (100.00%) |"), "{md}");
    assert!(md.contains("- `ccl sim --structure programs/structures/single.grs --max-ticks 50`: tick_limit"), "{md}");
}

#[test]
fn shards_merge_into_the_whole_campaign() {
    let runs = tmp("shard.runs");
    std::fs::write(&runs, RUNS).unwrap();
    let mut dirs = Vec::new();
    for i in 0..2 {
        let d = tmp(&format!("shard{i}.out"));
        let o = ccl(&[
            "campaign",
            "run",
            runs.to_str().unwrap(),
            "--jobs",
            "1",
            "--shard",
            &format!("{i}/2"),
            "--out",
            d.to_str().unwrap(),
        ]);
        assert!(o.status.code() == Some(0) || o.status.code() == Some(1), "{}", text(&o.stderr));
        dirs.push(d);
    }
    // Shard 0 has lines 2 and 5, shard 1 line 4 (every second run).
    let lines = |d: &Path| {
        results(d).iter().filter(|r| r["reference"] == false).map(|r| r["line"].as_u64().unwrap()).collect::<Vec<_>>()
    };
    assert_eq!(lines(&dirs[0]), vec![2, 5]);
    assert_eq!(lines(&dirs[1]), vec![4]);
    let merged = tmp("merged.out");
    let o = ccl(&[
        "campaign",
        "merge",
        dirs[0].to_str().unwrap(),
        dirs[1].to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let r = results(&merged);
    assert_eq!(r.len(), 4, "one reference run (both shards ran it) and three runs");
    let s = summary(&merged);
    assert_eq!((s["runs"].as_u64(), s["completed"].as_u64()), (Some(3), Some(2)));
    assert_eq!(s["failed"][0]["line"], 5);
}

#[test]
fn resume_keeps_the_recorded_runs_and_runs_the_rest() {
    let runs = tmp("resume.runs");
    std::fs::write(&runs, RUNS).unwrap();
    let d = tmp("resume.out");
    let run = |extra: &[&str]| {
        let mut args = vec!["campaign", "run", runs.to_str().unwrap(), "--jobs", "1", "--out", d.to_str().unwrap()];
        args.extend_from_slice(extra);
        let o = ccl(&args);
        assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    };
    run(&["--shard", "0/2"]);
    // An interrupted campaign: the reference and line 2 recorded (line 2 marked to see that it
    // is kept, not re-run), a result of a run no longer in the file, a line cut short.
    let mut kept: Vec<Value> = results(&d).into_iter().filter(|r| r["line"] != 5).collect();
    assert_eq!(kept.len(), 2);
    kept[1]["wall_s"] = 4242.0.into();
    let mut stale = kept[1].clone();
    stale["line"] = 9.into();
    let mut text_out: String = kept.iter().chain([&stale]).map(|r| format!("{r}\n")).collect();
    text_out.push_str("{\"line\": 4, \"ar");
    std::fs::write(d.join("results.jsonl"), text_out).unwrap();
    run(&["--resume"]);
    let r = results(&d);
    let lines: Vec<_> = r.iter().map(|r| (r["reference"].as_bool().unwrap(), r["line"].as_u64().unwrap())).collect();
    assert_eq!(lines, vec![(true, 0), (false, 2), (false, 4), (false, 5)], "each run once, in line order");
    assert_eq!(r[1]["wall_s"], 4242.0, "the recorded run is kept");
    assert_eq!(summary(&d)["runs"], 3);
    // Line 5 failed (its tick limit): --retry-failed runs it again, and only it.
    let marked: String = results(&d)
        .into_iter()
        .map(|mut r| {
            if r["line"] == 5 {
                r["wall_s"] = 999.0.into();
            }
            format!("{r}\n")
        })
        .collect();
    std::fs::write(d.join("results.jsonl"), marked).unwrap();
    run(&["--resume", "--retry-failed"]);
    let r = results(&d);
    assert_eq!(r.len(), 4);
    assert_eq!(r[1]["wall_s"], 4242.0, "a run that completed is kept");
    assert_ne!(r[3]["wall_s"], 999.0, "the failed run ran again");
    assert_eq!(r[3]["line"], 5);
}

#[test]
fn gen_writes_the_standard_sweeps() {
    let single = ["--structure", "programs/structures/single.grs"];
    // A restart of the one tile at every 250 ticks of its ~1,000-tick run.
    let restarts = generate(&[&["restart", "--every", "250"][..], &single[..]].concat());
    assert!(restarts.len() >= 3, "{restarts:?}");
    assert!(restarts.iter().all(|l| l.contains("--fault restart:") && l.ends_with(":0,0")), "{restarts:?}");
    // The one node can be removed from its placement to the lift: one run per moment at which
    // the removal fires, the first right after the placement; crossed with two loss levels.
    let removals = generate(&[&["remove", "--every", "100", "--loss", "0,0.1"][..], &single[..]].concat());
    assert!(removals.iter().any(|l| l.contains("frame-loss:0.1")), "{removals:?}");
    let ticks: Vec<u64> = removals
        .iter()
        .filter(|l| !l.contains("frame-loss"))
        .map(|l| l.split("remove:").nth(1).unwrap().split(':').next().unwrap().parse().unwrap())
        .collect();
    assert!(!ticks.is_empty() && ticks.windows(2).all(|w| w[0] < w[1]), "{ticks:?}");
    // --before-lifts: only the moments just before each lift (the header names their ticks).
    let o = ccl(&["campaign", "gen", "remove", "--before-lifts", "30", "--every", "3"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    let lifts: Vec<u64> = out
        .split("before its lifts at ")
        .nth(1)
        .and_then(|r| r.lines().next())
        .map(|r| r.split(", ").filter_map(|n| n.trim().parse().ok()).collect())
        .unwrap_or_default();
    assert_eq!(lifts.len(), 2, "the default structure's two lifts in the header:\n{out}");
    let late: Vec<u64> = out
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.split("remove:").nth(1).unwrap().split(':').next().unwrap().parse().unwrap())
        .collect();
    assert!(late.len() > 100, "{late:?}");
    assert!(late.iter().all(|t| lifts.iter().any(|l| *t <= *l && *t + 30 >= *l)), "lifts {lifts:?}: {late:?}");
    // Random combinations: seeded, so the same command writes the same file.
    let a = generate(&[&["random", "--count", "20", "--gen-seed", "5"][..], &single[..]].concat());
    let b = generate(&[&["random", "--count", "20", "--gen-seed", "5"][..], &single[..]].concat());
    assert_eq!(a.len(), 20);
    assert_eq!(a, b);
    assert!(
        a.iter()
            .all(|l| (1..=3).contains(&l.matches("--fault").count().saturating_sub(l.matches("frame-loss").count())))
    );
    // Every generated line is a valid run: the campaign runner accepts the file.
    let f = tmp("gen.runs");
    std::fs::write(&f, a.join("\n")).unwrap();
    let o =
        ccl(&["campaign", "run", f.to_str().unwrap(), "--shard", "0/20", "--out", tmp("gen.out").to_str().unwrap()]);
    assert!(o.status.code() == Some(0) || o.status.code() == Some(1), "{}", text(&o.stderr));
}

#[test]
fn bad_runs_files_are_refused_with_their_line() {
    let f = tmp("bad.runs");
    std::fs::write(&f, "--seed 1\n\n--no-such-option\n").unwrap();
    let o = ccl(&["campaign", "run", f.to_str().unwrap(), "--out", tmp("bad.out").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(65));
    assert!(text(&o.stderr).contains("bad.runs:3:"), "{}", text(&o.stderr));
    let o = ccl(&["campaign", "run", "no/such/file.runs"]);
    assert_eq!(o.status.code(), Some(66), "{}", text(&o.stderr));
    let good = tmp("good.runs");
    std::fs::write(&good, "--seed 1\n").unwrap();
    let o = ccl(&["campaign", "run", good.to_str().unwrap(), "--shard", "3/3"]);
    assert_eq!(o.status.code(), Some(64), "{}", text(&o.stderr));
    // A file of comments only is not a campaign that all completed.
    let empty = tmp("empty.runs");
    std::fs::write(&empty, "# nothing here\n\n").unwrap();
    let o = ccl(&["campaign", "run", empty.to_str().unwrap(), "--out", tmp("empty.out").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(65), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("empty.runs' has no runs"), "{}", text(&o.stderr));
    assert!(!tmp("empty.out").exists(), "nothing is written for it");
    // A shard may hold none of a file's runs (more shards than lines): that is no error.
    let o =
        ccl(&["campaign", "run", good.to_str().unwrap(), "--shard", "1/2", "--out", tmp("none.out").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
}

/// Renders the report in headless Chromium (when it is installed; required under CCL_CI=1)
/// and checks that a screenshot of the right size came out.
fn check_in_chromium(page: &Path) {
    let chromium = ["/usr/bin/chromium", "/usr/bin/chromium-browser"].iter().map(PathBuf::from).find(|p| p.exists());
    let Some(chromium) = chromium else {
        assert!(std::env::var("CCL_CI").as_deref() != Ok("1"), "Chromium is missing and CCL_CI=1");
        eprintln!("note: Chromium not found: the campaign report is checked as HTML only");
        return;
    };
    let shot = tmp("campaign-report.png");
    let profile = tmp("chromium-profile");
    let o = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            &format!("--user-data-dir={}", profile.display()),
            "--window-size=1200,900",
            &format!("--screenshot={}", shot.display()),
            &format!("file://{}", page.display()),
        ])
        .output()
        .expect("run chromium");
    let png = std::fs::read(&shot).unwrap_or_else(|_| panic!("no screenshot: {}", text(&o.stderr)));
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let (w, h) =
        (u32::from_be_bytes(png[16..20].try_into().unwrap()), u32::from_be_bytes(png[20..24].try_into().unwrap()));
    assert_eq!((w, h), (1200, 900));
}

/// A small sample of the documented sweeps (docs/campaigns.md, scripts/campaigns.sh): single
/// faults of every kind on the beam, the column and the default structure, under 0% and 10%
/// frame loss. Every run must complete; the full sweeps run with `scripts/campaigns.sh`.
#[test]
fn a_sample_of_the_documented_sweeps_completes() {
    let mut lines = Vec::new();
    for (structure, kind) in [
        ("beam", "restart"),
        ("beam", "remove"),
        ("column", "drop"),
        ("column", "arm"),
        ("default", "remove"),
        ("default", "restart"),
    ] {
        let path = format!("programs/structures/{structure}.grs");
        lines.extend(generate(&[
            kind,
            "--structure",
            &path,
            "--every",
            "500",
            "--loss",
            "0,0.1",
            "--sim-args",
            "--arm-motion fixed",
            "--sample",
            "6",
            "--gen-seed",
            "3",
        ]));
    }
    assert_eq!(lines.len(), 36);
    every_run_completes("sample", &lines);
}

#[test]
fn a_sample_of_the_window_before_the_lifts_completes_under_heavy_loss() {
    // docs/campaigns.md, "Check after withdrawable lift requests": removals and restarts in the
    // ticks where the tiles ask for the lift, which 30% loss spreads out.
    let mut lines = Vec::new();
    for kind in ["remove", "restart"] {
        lines.extend(generate(&[
            kind,
            "--before-lifts",
            "4",
            "--every",
            "1",
            "--loss",
            "0.3",
            "--seeds",
            "1",
            "--sim-args",
            "--arm-motion fixed",
            "--sample",
            "4",
            "--gen-seed",
            "2",
        ]));
    }
    assert_eq!(lines.len(), 8);
    every_run_completes("window", &lines);
}

/// The runs `ccl campaign gen ARGS` writes (its `#` lines left out); it must succeed.
fn generate(args: &[&str]) -> Vec<String> {
    let mut a = vec!["campaign", "gen"];
    a.extend_from_slice(args);
    let o = ccl(&a);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    text(&o.stdout).lines().filter(|l| !l.starts_with('#')).map(String::from).collect()
}

/// Runs `lines` as a campaign named `name`: every run must complete.
fn every_run_completes(name: &str, lines: &[String]) {
    let runs = tmp(&format!("{name}.runs"));
    std::fs::write(&runs, lines.join("\n")).unwrap();
    let out = tmp(&format!("{name}.out"));
    let o = ccl(&["campaign", "run", runs.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "every run of the sample must complete:\n{}", text(&o.stdout));
    assert_eq!(summary(&out)["completed"], lines.len());
}
