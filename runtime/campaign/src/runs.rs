//! RUNS files: one `ccl sim` run per line (its arguments, shell-quoted), `#` comments and blank
//! lines ignored. Every line is checked against `ccl sim`'s options before anything runs, so a
//! typo on line 4,000 fails the campaign at once, with its line number.

use ccl_sim::cli::SimArgs;
use ccl_sim::faults::Fault;
use clap::Parser;

/// One run: a line of a RUNS file.
#[derive(Clone, Debug, PartialEq)]
pub struct RunLine {
    /// 1-based line number in the RUNS file.
    pub line: usize,
    /// The `ccl sim` arguments.
    pub args: Vec<String>,
    /// What the run is, for grouping results.
    pub class: RunClass,
}

/// How a run is grouped in the results: its structure, the kinds of its faults and its
/// frame loss.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunClass {
    /// The structure (file stem, `default` for the bundled one), with the map's stem (or the
    /// testbed) after `@` when there is one, and the tile program's stem and the rules in
    /// parentheses when they are not the default ones.
    pub structure: String,
    /// The fault class: `none`, `remove`, `restart`, `drop`, `arm`, or `combo` for two or
    /// more faults (frame loss not counted).
    pub class: String,
    /// Number of faults other than frame loss.
    pub faults: usize,
    /// Frame loss rate.
    pub loss: f64,
}

/// The argument parser of one line: `ccl sim`'s own.
#[derive(Parser, Debug)]
#[command(name = "ccl sim", no_binary_name = true)]
struct Line {
    #[command(flatten)]
    sim: SimArgs,
}

/// Parses one line's arguments as `ccl sim` would.
pub fn parse_sim_args(args: &[String]) -> Result<SimArgs, String> {
    Line::try_parse_from(args).map(|l| l.sim).map_err(|e| {
        let text = e.to_string();
        text.lines().next().unwrap_or("invalid arguments").trim_start_matches("error: ").to_string()
    })
}

fn stem(p: &std::path::Path) -> String {
    p.file_stem().map_or_else(|| p.display().to_string(), |s| s.to_string_lossy().into_owned())
}

impl RunClass {
    /// The class of a run with these arguments.
    pub fn of(a: &SimArgs) -> Result<RunClass, String> {
        let mut structure = a.structure.as_deref().map_or_else(|| "default".to_string(), stem);
        if let Some(m) = &a.map {
            structure = format!("{structure}@{}", stem(m));
        } else if let Some(t) = &a.testbed {
            structure = format!("{structure}@{t}");
        }
        // Another tile program or the seed's rules make another system: grouped apart.
        if let Some(p) = &a.program {
            structure = format!("{structure} ({})", stem(p));
        }
        if a.rules != ccl_sim::config::Rules::Column {
            structure = format!("{structure} ({} rules)", a.rules.name());
        }
        let mut kinds: Vec<&'static str> = Vec::new();
        let mut loss = 0.0;
        let mut faults = 0;
        for spec in &a.fault {
            match Fault::parse(spec)? {
                Fault::FrameLoss(r) => loss = r,
                f => {
                    faults += 1;
                    kinds.push(match f {
                        Fault::Remove { .. } => "remove",
                        Fault::Restart { .. } => "restart",
                        Fault::Drop { .. } => "drop",
                        Fault::Arm { .. } => "arm",
                        Fault::FrameLoss(_) => "loss",
                    });
                }
            }
        }
        let class = match faults {
            0 => "none".to_string(),
            1 => kinds[0].to_string(),
            _ => "combo".to_string(),
        };
        Ok(RunClass { structure, class, faults, loss })
    }
}

/// Parses a RUNS file (`name` is used in error messages).
pub fn parse(text: &str, name: &str) -> Result<Vec<RunLine>, String> {
    let mut runs = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let body = raw.trim();
        if body.is_empty() || body.starts_with('#') {
            continue;
        }
        let args = shlex::split(body).ok_or_else(|| format!("{name}:{line}: unbalanced quotes"))?;
        let sim = parse_sim_args(&args).map_err(|m| format!("{name}:{line}: {m}"))?;
        let class = RunClass::of(&sim).map_err(|m| format!("{name}:{line}: --fault: {m}"))?;
        runs.push(RunLine { line, args, class });
    }
    Ok(runs)
}

/// The runs of shard `i` of `n` (every n-th run, starting with the i-th, 0-based).
pub fn shard(runs: Vec<RunLine>, i: usize, n: usize) -> Vec<RunLine> {
    runs.into_iter().enumerate().filter(|(k, _)| k % n == i).map(|(_, r)| r).collect()
}

/// Parses `--shard I/N` (0 <= I < N).
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (i, n) = s.split_once('/').ok_or_else(|| format!("--shard '{s}': expected I/N, e.g. 0/4"))?;
    let i: usize = i.trim().parse().map_err(|_| format!("--shard '{s}': '{i}' is not a number"))?;
    let n: usize = n.trim().parse().map_err(|_| format!("--shard '{s}': '{n}' is not a number"))?;
    if n == 0 || i >= n {
        return Err(format!("--shard '{s}': need 0 <= I < N"));
    }
    Ok((i, n))
}

/// Options that do not change what a run does (limits and outputs), or that make it a
/// disturbed one (faults, the seed of their randomness): the reference run leaves them out.
const NOT_IN_REFERENCE: &[&str] =
    &["--fault", "--seed", "--max-ticks", "--stall-ticks", "--events", "--trace", "--report", "--hil"];

/// The run's arguments without its faults, seed, limits and outputs: the undisturbed run it
/// is compared with.
pub fn reference_args(args: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if NOT_IN_REFERENCE.contains(&a.as_str()) {
            it.next();
        } else if !NOT_IN_REFERENCE.iter().any(|o| a.starts_with(&format!("{o}="))) && a != "--json" && a != "-q" {
            out.push(a.clone());
        }
    }
    out
}

/// One argument as a shell reads it back: bare when it has no character a shell treats
/// specially (fault specs stay readable), quoted otherwise.
pub fn quote(a: &str) -> String {
    let plain = !a.is_empty() && a.chars().all(|c| c.is_ascii_alphanumeric() || "_./:,=@+%-".contains(c));
    if plain { a.to_string() } else { shlex::try_quote(a).map_or_else(|_| a.to_string(), |q| q.into_owned()) }
}

/// The command that reproduces a run, shell-quoted.
pub fn command_line(args: &[String]) -> String {
    let quoted: Vec<String> = args.iter().map(|a| quote(a)).collect();
    format!("ccl sim {}", quoted.join(" ")).trim_end().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_comments_classes_and_errors() {
        let text = "# a campaign\n\n--fault remove:10:0,0:1\n--structure programs/structures/tower.grs --fault 'restart:5:1,1' --fault frame-loss:0.1\n  # indented comment\n--fault drop:1:0,0:A --fault arm:3:0,0:B:50 --seed 3\n";
        let runs = parse(text, "R").unwrap();
        assert_eq!(runs.iter().map(|r| r.line).collect::<Vec<_>>(), vec![3, 4, 6]);
        assert_eq!(runs[0].class.class, "remove");
        assert_eq!(runs[0].class.structure, "default");
        assert_eq!(runs[1].class.structure, "tower");
        assert_eq!(runs[1].class.class, "restart");
        assert_eq!(runs[1].class.loss, 0.1);
        assert_eq!(runs[2].class.class, "combo");
        assert_eq!(runs[2].class.faults, 2);
        let r = parse("--rules seed --program p/t.ccl\n", "R").unwrap();
        assert_eq!(r[0].class.structure, "default (t) (seed rules)");
        let e = parse("--fault remove:1:0,0:1\n--no-such-option\n", "R").unwrap_err();
        assert!(e.starts_with("R:2: "), "{e}");
        let e = parse("--fault explode:1\n", "R").unwrap_err();
        assert!(e.starts_with("R:1: --fault") && e.contains("unknown kind"), "{e}");
        assert!(parse("--fault 'x\n", "R").unwrap_err().contains("R:1: unbalanced"));
    }

    #[test]
    fn shards_partition_the_runs() {
        let runs = parse("--seed 1\n--seed 2\n--seed 3\n--seed 4\n--seed 5\n", "R").unwrap();
        let mut all: Vec<usize> = (0..3).flat_map(|i| shard(runs.clone(), i, 3)).map(|r| r.line).collect();
        all.sort();
        assert_eq!(all, vec![1, 2, 3, 4, 5]);
        assert_eq!(shard(runs, 1, 3).iter().map(|r| r.line).collect::<Vec<_>>(), vec![2, 5]);
        assert_eq!(parse_shard("2/4"), Ok((2, 4)));
        assert!(parse_shard("4/4").is_err());
        assert!(parse_shard("x").is_err());
    }

    #[test]
    fn references_drop_faults_and_seeds() {
        let args: Vec<String> =
            ["--structure", "s.grs", "--fault", "remove:1:0,0:1", "--seed", "4", "--fault=frame-loss:0.1"]
                .iter()
                .map(|s| s.to_string())
                .collect();
        assert_eq!(reference_args(&args), vec!["--structure".to_string(), "s.grs".into()]);
        assert_eq!(command_line(&["--fault".into(), "a b".into()]), "ccl sim --fault 'a b'");
        assert_eq!(command_line(&["--fault".into(), "remove:1:0,0:1".into()]), "ccl sim --fault remove:1:0,0:1");
    }
}
