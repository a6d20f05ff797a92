//! Running a campaign: every run is its own `ccl sim` process (a run that fails, panics or
//! hangs cannot take the campaign down), on `--jobs` worker threads, with a progress bar.
//! Results are appended to `results.jsonl` as runs finish and rewritten in line order at the
//! end, so an interrupted campaign keeps what it ran.

use crate::results::{RunResult, Summary};
use crate::runs::{RunClass, RunLine, command_line, reference_args};
use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use wait_timeout::ChildExt;

/// How to run a campaign.
#[derive(Clone, Debug)]
pub struct ExecOptions {
    /// The `ccl` executable each run starts.
    pub exe: PathBuf,
    /// Worker threads (parallel runs).
    pub jobs: usize,
    /// Wall-clock limit of one run; a run over it is killed and counted as failed.
    pub timeout: Duration,
    /// Where results go.
    pub out: PathBuf,
    /// Draw a progress bar (on a terminal).
    pub progress: bool,
    /// Keep the runs an earlier, interrupted campaign already recorded in `out`'s
    /// `results.jsonl` and run only the others.
    pub resume: bool,
    /// With `resume`: run the recorded runs that failed again too (a program fixed since, or
    /// runs killed by the timeout while the campaign was stopped).
    pub retry_failed: bool,
}

/// Runs one `ccl sim` with `args` (adding `-q --json`, and `--threads 1`: the campaign runs
/// one per core already); never fails, whatever the run does.
pub fn run_one(
    exe: &Path,
    args: &[String],
    timeout: Duration,
) -> (Option<i32>, f64, Option<serde_json::Value>, Option<String>) {
    let start = Instant::now();
    let mut cmd = Command::new(exe);
    cmd.arg("sim").args(args);
    if !args.iter().any(|a| a == "--json") {
        cmd.arg("--json");
    }
    if !args.iter().any(|a| a == "-q" || a == "--quiet") {
        cmd.arg("-q");
    }
    if !args.iter().any(|a| a == "--threads" || a.starts_with("--threads=")) {
        cmd.args(["--threads", "1"]);
    }
    let mut child = match cmd.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn() {
        Ok(c) => c,
        Err(e) => return (None, 0.0, None, Some(format!("cannot start {}: {e}", exe.display()))),
    };
    // Read both pipes on their own threads, so a run that writes a lot never blocks.
    let mut out_pipe = child.stdout.take();
    let mut err_pipe = child.stderr.take();
    let out_t = std::thread::spawn(move || {
        let mut s = String::new();
        if let Some(p) = out_pipe.as_mut() {
            let _ = p.read_to_string(&mut s);
        }
        s
    });
    let err_t = std::thread::spawn(move || {
        let mut s = String::new();
        if let Some(p) = err_pipe.as_mut() {
            let _ = p.take(64 * 1024).read_to_string(&mut s);
        }
        s
    });
    let status = match child.wait_timeout(timeout) {
        Ok(Some(st)) => Some(st),
        Ok(None) | Err(_) => {
            let _ = child.kill();
            let _ = child.wait();
            None
        }
    };
    let wall = start.elapsed().as_secs_f64();
    let stdout = out_t.join().unwrap_or_default();
    let stderr = err_t.join().unwrap_or_default();
    let summary = stdout.lines().last().and_then(|l| serde_json::from_str::<serde_json::Value>(l).ok());
    let exit = status.and_then(|s| s.code());
    let error = match (&status, &summary) {
        (None, _) => Some(format!("killed after the {} s timeout", timeout.as_secs())),
        (Some(_), None) => Some(tail(&stderr, 20)),
        _ => None,
    };
    (exit, wall, summary, error)
}

/// The results an interrupted campaign recorded: every complete line of `path` (none when it
/// does not exist). A run killed with the campaign has no line, so it runs again.
fn recorded(path: &Path) -> Vec<RunResult> {
    let Ok(text) = std::fs::read_to_string(path) else { return Vec::new() };
    text.lines().filter_map(|l| serde_json::from_str(l).ok()).collect()
}

fn tail(s: &str, n: usize) -> String {
    let lines: Vec<&str> = s.lines().collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}

/// Runs `runs` (and the undisturbed reference run of every structure among them) and writes
/// `results.jsonl`, `summary.json` and `report.html` into `opts.out`.
pub fn run(runs: &[RunLine], opts: &ExecOptions) -> Result<Summary, String> {
    std::fs::create_dir_all(&opts.out).map_err(|e| format!("cannot create '{}': {e}", opts.out.display()))?;
    // The undisturbed run of each structure, once.
    let mut refs: BTreeMap<Vec<String>, RunClass> = BTreeMap::new();
    for r in runs {
        let args = reference_args(&r.args);
        refs.entry(args).or_insert_with(|| RunClass { class: "none".into(), faults: 0, loss: 0.0, ..r.class.clone() });
    }
    let mut jobs: Vec<(usize, Vec<String>, RunClass, bool)> =
        refs.into_iter().map(|(args, class)| (0, args, class, true)).collect();
    jobs.extend(runs.iter().map(|r| (r.line, r.args.clone(), r.class.clone(), false)));
    let path = opts.out.join("results.jsonl");
    let mut done = if opts.resume { recorded(&path) } else { Vec::new() };
    // Keep only results of this campaign's runs (the RUNS file may have changed), once each.
    let wanted: std::collections::HashSet<_> = jobs.iter().map(|(l, a, _, r)| (*r, *l, a.clone())).collect();
    let mut kept = std::collections::HashSet::new();
    done.retain(|r| {
        let key = (r.reference, r.line, r.args.clone());
        let retry = opts.retry_failed && !r.reference && !r.succeeded();
        !retry && wanted.contains(&key) && kept.insert(key)
    });
    jobs.retain(|(line, args, _, reference)| !kept.contains(&(*reference, *line, args.clone())));
    // Rewrite what was kept (dropping a line cut short by the interruption), then append.
    let mut file = std::fs::File::create(&path).map_err(|e| format!("cannot write '{}': {e}", path.display()))?;
    for r in &done {
        writeln!(file, "{}", serde_json::to_string(r).unwrap_or_default())
            .map_err(|e| format!("cannot write '{}': {e}", path.display()))?;
    }
    let sink = Arc::new(Mutex::new((file, done)));
    let next = Arc::new(AtomicUsize::new(0));
    let jobs = Arc::new(jobs);
    let bar = if opts.progress {
        let b = indicatif::ProgressBar::new(jobs.len() as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "campaign [{bar:30}] {pos}/{len} runs, {msg} failed, {elapsed_precise} (eta {eta})",
        ) {
            b.set_style(style.progress_chars("=> "));
        }
        b.set_message("0");
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let failed = Arc::new(AtomicUsize::new(0));
    let workers: Vec<_> = (0..opts.jobs.max(1))
        .map(|_| {
            let (jobs, next, sink, bar, failed, opts) =
                (jobs.clone(), next.clone(), sink.clone(), bar.clone(), failed.clone(), opts.clone());
            std::thread::spawn(move || {
                loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    let Some((line, args, class, reference)) = jobs.get(k).cloned() else { break };
                    let (exit, wall, summary, error) = run_one(&opts.exe, &args, opts.timeout);
                    let result = RunResult {
                        line,
                        command: command_line(&args),
                        args,
                        class,
                        reference,
                        exit,
                        wall_s: (wall * 1000.0).round() / 1000.0,
                        summary,
                        error,
                    };
                    if !reference && !result.succeeded() {
                        let n = failed.fetch_add(1, Ordering::SeqCst) + 1;
                        bar.set_message(n.to_string());
                    }
                    if let Ok(mut g) = sink.lock() {
                        let _ = writeln!(g.0, "{}", serde_json::to_string(&result).unwrap_or_default());
                        g.1.push(result);
                    }
                    bar.inc(1);
                }
            })
        })
        .collect();
    for w in workers {
        let _ = w.join();
    }
    bar.finish_and_clear();
    let mut results = match Arc::try_unwrap(sink) {
        Ok(m) => m.into_inner().map(|g| g.1).unwrap_or_default(),
        Err(s) => s.lock().map(|g| g.1.clone()).unwrap_or_default(),
    };
    results.sort_by(|a, b| (!a.reference, a.line, &a.args).cmp(&(!b.reference, b.line, &b.args)));
    crate::results::write_all(&opts.out, &results)
}
