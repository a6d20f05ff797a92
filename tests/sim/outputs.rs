//! `ccl sim` tests: what a run writes. Equal inputs and seed give the same bytes, the trace is
//! in time order and can-utils read it, the default run's events equal the golden log, and the
//! HTML report is self-contained and renders in headless Chromium.

use super::*;

/// Two runs with equal inputs and seed (frame loss and other faults included) write the same
/// bytes; another seed loses other frames, so its trace differs. On the 2x4 wall (8 tiles,
/// every code path of the default run, a fraction of its time).
pub(crate) fn determinism() -> TestResult {
    let go = |tag: &str, seed: &str| -> Result<(Run, Vec<u8>, Vec<u8>), Failed> {
        let tr = tmp(&format!("det-{tag}.log"));
        let ev = tmp(&format!("det-{tag}.events.jsonl"));
        let run = sim(&strs(&[
            "--structure",
            "programs/structures/wall.grs",
            "--max-ticks",
            "100000",
            "--seed",
            seed,
            "--fault",
            "frame-loss:0.03",
            "--fault",
            // Late, after tile (0,1) placed it (a removal that fires right after a
            // placement can go unseen: see programs/README.md, known limitations).
            "remove:4000:0,1:2",
            "--fault",
            "arm:700:1,2:B:120",
            "--trace",
            tr.to_str().unwrap(),
            "--events",
            ev.to_str().unwrap(),
        ]));
        let t = std::fs::read(&tr).map_err(|e| run.fail(&format!("no trace: {e}")))?;
        let e = std::fs::read(&ev).map_err(|e| run.fail(&format!("no event log: {e}")))?;
        Ok((run, t, e))
    };
    let (a, ta, ea) = go("a", "11")?;
    assert_success(&a)?;
    let (b, tb, eb) = go("b", "11")?;
    check(a.status == b.status, &b, "equal runs ended differently")?;
    check(!ta.is_empty(), &a, "the trace is empty")?;
    check(ta == tb, &b, &format!("traces differ ({} and {} bytes)", ta.len(), tb.len()))?;
    check(ea == eb, &b, "event logs differ")?;
    check(a.stdout == b.stdout, &b, "the JSON summaries differ")?;
    // candump log format, one interface per bus: backbone and arm<ID>.
    let text = String::from_utf8_lossy(&ta);
    let first_line = text.lines().next().unwrap_or_default();
    check(
        first_line.starts_with('(') && first_line.contains(") ") && first_line.contains('#'),
        &a,
        &format!("not a candump log line: {first_line}"),
    )?;
    check(text.lines().any(|l| l.contains(") backbone ")), &a, "no backbone frame in the trace")?;
    check(text.lines().any(|l| l.contains(") arm0 ")), &a, "no arm0 frame in the trace")?;
    check(text.lines().any(|l| l.contains(") arm7 ")), &a, "no arm7 frame in the trace")?;
    let (c, tc, _) = go("c", "12")?;
    check(tc != ta, &c, "a different seed with frame loss gave the same trace")?;
    Ok(())
}

/// The default run's `--trace` is in time order across every bus, and can-utils' `log2asc`
/// converts it with its header printed once (it printed it again for every frame that was
/// earlier than one before it, and for every frame of second 0).
pub(crate) fn trace_in_time_order() -> TestResult {
    let b = baseline()?;
    let text = std::fs::read_to_string(&b.trace).map_err(|e| b.run.fail(&format!("no trace: {e}")))?;
    let mut last = (0u64, 0u64);
    let mut ifaces = std::collections::BTreeSet::new();
    for (n, line) in text.lines().enumerate() {
        let parsed = line.strip_prefix('(').and_then(|l| l.split_once(") ")).and_then(|(ts, rest)| {
            let (s, us) = ts.split_once('.')?;
            Some(((s.parse::<u64>().ok()?, us.parse::<u64>().ok()?), rest.split_whitespace().next()?))
        });
        let Some((ts, iface)) = parsed else {
            return Err(b.run.fail(&format!("trace line {}: not a candump line: {line}", n + 1)));
        };
        check(ts >= last, &b.run, &format!("trace line {}: earlier than the line before it: {line}", n + 1))?;
        last = ts;
        ifaces.insert(iface.to_string());
    }
    check(ifaces.len() == 10, &b.run, &format!("expected the backbone and 9 arm buses, found {ifaces:?}"))?;
    let out = match Command::new("log2asc").arg("-I").arg(&b.trace).args(&ifaces).output() {
        Ok(o) => o,
        Err(e) => {
            if std::env::var("CCL_CI").as_deref() == Ok("1") {
                return Err(format!("log2asc (can-utils) is missing and CCL_CI=1: {e}").into());
            }
            eprintln!("    note: log2asc (can-utils) not found; the conversion was not checked");
            return Ok(());
        }
    };
    let asc = String::from_utf8_lossy(&out.stdout);
    check(out.status.success(), &b.run, &format!("log2asc failed: {}", String::from_utf8_lossy(&out.stderr)))?;
    let headers = asc.lines().filter(|l| l.starts_with("date ")).count();
    check(headers == 1, &b.run, &format!("log2asc printed its header {headers} times"))?;
    let frames = asc.lines().filter(|l| l.contains(" Rx ")).count();
    let lines = text.lines().count();
    check(frames == lines, &b.run, &format!("log2asc converted {frames} of {lines} frames"))
}

pub(crate) fn golden_events() -> TestResult {
    let b = baseline()?;
    let path = Path::new(ROOT).join(GOLDEN);
    if std::env::var_os("SIM_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).map_err(|e| e.to_string())?;
        std::fs::write(&path, &b.events_text).map_err(|e| e.to_string())?;
        eprintln!("    blessed {GOLDEN} ({} events)", b.events.len());
        return Ok(());
    }
    let want = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read {GOLDEN} ({e}); create it with `SIM_BLESS=1 cargo test --test sim`"))?;
    if want == b.events_text {
        return Ok(());
    }
    let (w, g): (Vec<&str>, Vec<&str>) = (want.lines().collect(), b.events_text.lines().collect());
    let i = w.iter().zip(&g).position(|(a, b)| a != b).unwrap_or(w.len().min(g.len()));
    let ctx = |v: &[&str]| v.iter().skip(i.saturating_sub(2)).take(6).cloned().collect::<Vec<_>>().join("\n    ");
    Err(format!(
        "the event log of `ccl sim` differs from {GOLDEN} ({} lines expected, {} got), first at line {}:\n  expected:\n    {}\n  got:\n    {}\nIf the change is intended: SIM_BLESS=1 cargo test --test sim, and review the diff.",
        w.len(),
        g.len(),
        i + 1,
        ctx(&w),
        ctx(&g)
    )
    .into())
}

pub(crate) fn chromium() -> Option<PathBuf> {
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"].iter().map(PathBuf::from).find(|p| p.exists())
}

pub(crate) fn report_html() -> TestResult {
    let b = baseline()?;
    let html = std::fs::read_to_string(&b.report).map_err(|e| format!("no report: {e}"))?;
    let floors = b.json["floors_total"].as_u64().unwrap_or(0) as usize;
    check(html.starts_with("<!DOCTYPE html>"), &b.run, "not an HTML document")?;
    // Self-contained: nothing is fetched. The only URL allowed is the SVG namespace name.
    let stripped = html.replace("xmlns=\"http://www.w3.org/2000/svg\"", "");
    for bad in ["http://", "https://", "<script src", "<link", "src=\"", "url(", "@import"] {
        check(!stripped.contains(bad), &b.run, &format!("the report refers to something external: {bad:?}"))?;
    }
    let svgs = html.matches("<svg").count();
    check(
        svgs == floors + 4,
        &b.run,
        &format!(
            "expected {} <svg> (the backbone, a floor each, the timeline, the top view, the bus load), found {svgs}",
            floors + 4
        ),
    )?;
    check(html.contains("id=\"slider\"") && html.contains("id=\"play\""), &b.run, "no slider and play button")?;
    check(html.contains("aria-label=\"bus load\""), &b.run, "no bus load chart")?;
    check(html.matches("class=\"bus\"").count() == 10, &b.run, "not one bus load line per bus")?;
    check(html.contains("aria-label=\"backbone segments\""), &b.run, "no drawing of the backbone's segments")?;
    check(html.contains("Backbone: 1 segment</h2>"), &b.run, "the 3x3 backbone is not one segment")?;
    for f in 1..=floors {
        check(html.contains(&format!("aria-label=\"floor {f}\"")), &b.run, &format!("no drawing of floor {f}"))?;
        check(html.contains(&format!("floor {f} (lifted)")), &b.run, &format!("floor {f} is not shown lifted"))?;
    }
    check(html.contains("Tile jobs over time"), &b.run, "no timeline")?;
    for id in 0..9 {
        let label = format!(">tile {id} ({},{})</text>", id / 3, id % 3);
        check(html.contains(&label), &b.run, &format!("no timeline row for tile {id}"))?;
    }
    check(html.contains("<title>C* from tick"), &b.run, "the timeline shows no C* segment")?;
    check(html.matches("<circle").count() > 20, &b.run, "the floor drawings have no nodes")?;
    check(html.contains("structure complete"), &b.run, "the report does not say the structure is complete")?;

    let Some(chrome) = chromium() else {
        if std::env::var("CCL_CI").as_deref() == Ok("1") {
            return Err("Chromium is missing (apt-get install chromium) and CCL_CI=1".into());
        }
        eprintln!("    note: Chromium not found; the screenshot of the report was skipped");
        return Ok(());
    };
    let png = tmp("report.png");
    let url = format!("file://{}", b.report.canonicalize().map_err(|e| e.to_string())?.display());
    let bytes = chromium_screenshot(&chrome, &url, &png, "report", (1200, 900))?;
    check_png(&bytes, 1200, 900)?;

    // The viewer at two slider positions (`#tick=N` sets the slider): what the page shows is
    // what the event log says of that tick, and the two screenshots differ.
    let end = b.json["ticks"].as_u64().unwrap_or(0);
    let mut shots = Vec::new();
    for tick in [end / 5 / 20 * 20, end * 3 / 4 / 20 * 20] {
        let url = format!("{url}#tick={tick}");
        let dom = chromium_dom(&chrome, &url)?;
        let lifted: Vec<u64> =
            b.events.iter().filter(|e| e.kind == "lifted" && e.tick < tick).map(|e| e.tick).collect();
        let since = lifted.last().copied();
        let placed =
            b.events.iter().filter(|e| e.kind == "place" && e.tick < tick && since.is_none_or(|l| e.tick > l)).count();
        let want = format!("data-tick=\"{tick}\" data-placed=\"{placed}\" data-floor=\"{}\"", lifted.len());
        check(dom.contains(&want), &b.run, &format!("at tick {tick} the top view does not show {want}"))?;
        for t in 0..9u64 {
            let job = b.events.iter().rfind(|e| e.kind == "job" && e.tile == Some(t) && e.tick < tick);
            let job = job.map_or("-", |e| e.detail.as_str());
            let want = format!("<tspan id=\"job{t}\">{job}</tspan>");
            check(dom.contains(&want), &b.run, &format!("at tick {tick} tile {t} is not shown as {job}"))?;
        }
        check(dom.contains(&format!("tick {tick} (")), &b.run, &format!("the clock does not show tick {tick}"))?;
        let png = tmp(&format!("viewer-{tick}.png"));
        let bytes = chromium_screenshot(&chrome, &url, &png, &format!("viewer at {tick}"), (1200, 1800))?;
        check_png(&bytes, 1200, 1800)?;
        shots.push(bytes);
    }
    check(shots[0] != shots[1], &b.run, "the viewer looks the same at two ticks")
}

/// Headless Chromium's arguments for `url` (a fresh profile, nothing fetched).
pub(crate) fn chromium_args(extra: &[String], url: &str) -> Vec<String> {
    let profile = tmp(&format!("chromium-profile-{}", fxhash(url)));
    let mut args = vec![
        "--headless".to_string(),
        "--no-sandbox".into(),
        "--disable-gpu".into(),
        "--disable-background-networking".into(),
        "--disable-component-update".into(),
        "--disable-sync".into(),
        "--no-first-run".into(),
        format!("--user-data-dir={}", profile.display()),
    ];
    args.extend(extra.iter().cloned());
    args.push(url.to_string());
    args
}

/// The page's DOM after its script ran.
pub(crate) fn chromium_dom(chrome: &Path, url: &str) -> Result<String, Failed> {
    let out = Command::new(chrome)
        .args(chromium_args(&["--dump-dom".to_string()], url))
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .output()
        .map_err(|e| format!("cannot start {}: {e}", chrome.display()))?;
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// A screenshot of `url` into `png`; its bytes.
pub(crate) fn chromium_screenshot(
    chrome: &Path,
    url: &str,
    png: &Path,
    what: &str,
    size: (u32, u32),
) -> Result<Vec<u8>, Failed> {
    let _ = std::fs::remove_file(png);
    let args = chromium_args(
        &[format!("--screenshot={}", png.display()), format!("--window-size={},{}", size.0, size.1)],
        url,
    );
    let start = Instant::now();
    let mut child = Command::new(chrome)
        .args(&args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", chrome.display()))?;
    loop {
        if child.try_wait().map_err(|e| e.to_string())?.is_some() {
            break;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            let _ = child.wait();
            return Err("Chromium did not finish the screenshot within 120 s".into());
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    eprintln!("    [{:6.1} s] chromium --screenshot ({what})", start.elapsed().as_secs_f64());
    Ok(std::fs::read(png).map_err(|e| format!("Chromium wrote no screenshot: {e}"))?)
}

/// A PNG of the given size that is not blank: the signature, the IHDR size, and a size in
/// bytes that a single-colour image of that size never reaches (it compresses to ~4 KB).
pub(crate) fn check_png(bytes: &[u8], w: u32, h: u32) -> TestResult {
    if bytes.len() < 33 || &bytes[..8] != b"\x89PNG\r\n\x1a\n" || &bytes[12..16] != b"IHDR" {
        return Err("the screenshot is not a PNG".into());
    }
    let dim = |o: usize| u32::from_be_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let (pw, ph) = (dim(16), dim(20));
    if (pw, ph) != (w, h) {
        return Err(format!("the screenshot is {pw}x{ph}, expected {w}x{h}").into());
    }
    if bytes.len() < 20_000 {
        return Err(format!("the screenshot is only {} bytes: the page looks blank", bytes.len()).into());
    }
    Ok(())
}
