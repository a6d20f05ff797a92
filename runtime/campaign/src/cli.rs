//! `ccl campaign` arguments and dispatch.

use crate::exec::ExecOptions;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Duration;

/// The `ccl campaign` subcommands.
#[derive(clap::Subcommand, Debug)]
pub enum CampaignCommand {
    /// Run every line of a RUNS file (one `ccl sim` run per line) in parallel.
    Run(RunArgs),
    /// Write a RUNS file for a standard sweep.
    Gen(crate::sweep::GenArgs),
    /// Join the results of several shards (or campaigns) into one directory.
    Merge(MergeArgs),
    /// Print a results directory's summary as Markdown tables (as docs/campaigns.md has them).
    Table(TableArgs),
}

/// `ccl campaign table`.
#[derive(clap::Args, Debug)]
pub struct TableArgs {
    /// A results directory (with a summary.json).
    pub dir: PathBuf,
}

/// `ccl campaign run`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// The RUNS file: one run per line, each the arguments of one `ccl sim` run (`#` comments).
    pub runs: PathBuf,
    /// Runs at a time (default: the number of cores).
    #[arg(long, short)]
    pub jobs: Option<usize>,
    /// Run only shard I of N (every N-th run, starting with the I-th, 0-based), for a
    /// cluster's job array; join the shards with `ccl campaign merge`.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// The results directory (results.jsonl, summary.json, report.html).
    #[arg(long, value_name = "DIR", default_value = "campaign")]
    pub out: PathBuf,
    /// Wall-clock seconds after which one run is killed (and counted as failed).
    #[arg(long, value_name = "SECS", default_value_t = 1800)]
    pub timeout: u64,
    /// Go on with an interrupted campaign: keep the runs already in DIR's results.jsonl
    /// (same line, same arguments) and run only the rest.
    #[arg(long)]
    pub resume: bool,
    /// With --resume, run the recorded runs that failed again as well (after a fix to the
    /// program, or runs killed by --timeout while the campaign was stopped).
    #[arg(long, requires = "resume")]
    pub retry_failed: bool,
}

/// `ccl campaign merge`.
#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// Results directories (each with a results.jsonl).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Where the merged results go.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// Runs a campaign command; `exe` is the `ccl` executable that runs each simulation.
/// Returns the exit status: 0 when every run completed, 1 when some failed, 64 for usage
/// errors, 66 when an input cannot be read, 74 when results cannot be written.
pub fn run(cmd: CampaignCommand, exe: PathBuf) -> i32 {
    match cmd {
        CampaignCommand::Run(a) => run_cmd(a, exe),
        CampaignCommand::Gen(g) => match crate::sweep::generate(&g) {
            Ok(out) => {
                let text = out.text();
                match &g.output {
                    Some(p) => match std::fs::write(p, text) {
                        Ok(()) => {
                            eprintln!("ccl campaign gen: {} runs written to {}", out.runs.len(), p.display());
                            0
                        }
                        Err(e) => fail(74, format!("cannot write '{}': {e}", p.display())),
                    },
                    None => {
                        print!("{text}");
                        0
                    }
                }
            }
            Err(m) => fail(65, m),
        },
        CampaignCommand::Table(t) => {
            let path = t.dir.join("summary.json");
            let summary = std::fs::read_to_string(&path)
                .map_err(|e| (66, format!("cannot read '{}': {e}", path.display())))
                .and_then(|text| {
                    serde_json::from_str::<crate::results::Summary>(&text)
                        .map_err(|e| (65, format!("{}: not a campaign summary: {e}", path.display())))
                });
            match summary {
                Ok(s) => {
                    print!("{}", crate::markdown::render(&s));
                    0
                }
                Err((code, m)) => fail(code, m),
            }
        }
        CampaignCommand::Merge(m) => {
            let mut all = Vec::new();
            for d in &m.dirs {
                match crate::results::read(&d.join("results.jsonl")) {
                    Ok(r) => all.extend(r),
                    Err(e) => return fail(66, e),
                }
            }
            // A reference run appears in every shard: keep one of each.
            let mut seen = std::collections::HashSet::new();
            all.retain(|r| seen.insert((r.reference, r.line, r.args.clone())));
            all.sort_by(|a, b| (!a.reference, a.line, &a.args).cmp(&(!b.reference, b.line, &b.args)));
            if let Err(e) = std::fs::create_dir_all(&m.out) {
                return fail(74, format!("cannot create '{}': {e}", m.out.display()));
            }
            match crate::results::write_all(&m.out, &all) {
                Ok(s) => report(&s, &m.out),
                Err(e) => fail(74, e),
            }
        }
    }
}

fn fail(code: i32, msg: String) -> i32 {
    eprintln!("ccl campaign: {msg}");
    code
}

fn report(s: &crate::results::Summary, out: &std::path::Path) -> i32 {
    println!(
        "{} of {} runs completed ({:.2}%); results in {}",
        s.completed,
        s.runs,
        s.completion_rate * 100.0,
        out.display()
    );
    for f in s.failed.iter().take(20) {
        println!("  FAILED line {}: {}\n    {}", f.line, f.reason, f.command);
    }
    if s.failed.len() > 20 {
        println!("  ... and {} more (report.html lists every one)", s.failed.len() - 20);
    }
    if s.failed.is_empty() { 0 } else { 1 }
}

fn run_cmd(a: RunArgs, exe: PathBuf) -> i32 {
    let name = a.runs.display().to_string();
    let text = match std::fs::read_to_string(&a.runs) {
        Ok(t) => t,
        Err(e) => return fail(66, format!("cannot read '{name}': {e}")),
    };
    let mut runs = match crate::runs::parse(&text, &name) {
        Ok(r) => r,
        Err(m) => return fail(65, m),
    };
    // A campaign of nothing is a mistake (the wrong file, a `gen` that wrote elsewhere), not a
    // campaign that all completed. (A shard may hold none of a file's runs: that is fine.)
    if runs.is_empty() {
        return fail(65, format!("'{name}' has no runs (one `ccl sim` argument list per line; `#` starts a comment)"));
    }
    if let Some(s) = &a.shard {
        match crate::runs::parse_shard(s) {
            Ok((i, n)) => runs = crate::runs::shard(runs, i, n),
            Err(m) => return fail(64, m),
        }
    }
    let jobs = a.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 {
        return fail(64, "--jobs must be at least 1".into());
    }
    let opts = ExecOptions {
        exe,
        jobs,
        timeout: Duration::from_secs(a.timeout.max(1)),
        out: a.out.clone(),
        progress: std::io::stderr().is_terminal(),
        resume: a.resume,
        retry_failed: a.retry_failed,
    };
    match crate::exec::run(&runs, &opts) {
        Ok(s) => report(&s, &a.out),
        Err(e) => fail(74, e),
    }
}
