//! The editor support files of `editors/`: the Vim syntax file knows every keyword of the
//! lexer and colours a program as intended (run in Vim when it is installed: skipped with a
//! note otherwise, a failure under `CCL_CI=1`, where `.ci/run` installs it); the VS Code
//! grammar scopes `<>` as string concatenation; the extension has what `vsce package` asks for.

use ccl_lang::syntax::lexer::KEYWORDS;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn editors() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("editors")
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(editors().join(rel)).unwrap_or_else(|e| panic!("editors/{rel}: {e}"))
}

#[test]
fn the_vim_syntax_file_has_every_keyword_and_only_keywords() {
    let vim = read("vim/syntax/ccl.vim");
    let mut words = Vec::new();
    for line in vim.lines() {
        let Some(rest) = line.strip_prefix("syn keyword") else { continue };
        let mut it = rest.split_whitespace();
        let group = it.next().unwrap_or("");
        if group == "cclTodo" {
            continue;
        }
        words.extend(it.take_while(|w| !w.contains('=')).map(str::to_string));
    }
    for k in KEYWORDS {
        assert!(words.iter().any(|w| w == k), "editors/vim/syntax/ccl.vim lacks the keyword {k}");
    }
    for w in &words {
        assert!(KEYWORDS.contains(&w.as_str()), "editors/vim/syntax/ccl.vim: {w} is not a keyword");
    }
    assert!(read("vim/ftdetect/ccl.vim").contains("*.ccl"));
}

/// A fresh temporary directory for a test that runs `tool`, or `None` (with a note) when `tool`
/// is not installed: a failure instead under `CCL_CI=1`, where `.ci/run` installs it.
fn editor_dir(tool: &str, what: &str) -> Option<PathBuf> {
    if Command::new(tool).arg("--version").stdout(Stdio::null()).stderr(Stdio::null()).status().is_err() {
        assert!(std::env::var_os("CCL_CI").is_none_or(|v| v != "1"), "{tool} is missing, and CCL_CI=1 requires it");
        println!("note: {tool} is not installed; {what} is skipped");
        return None;
    }
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("editors-{tool}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    Some(dir)
}

#[test]
fn vim_colours_a_program() {
    let Some(dir) = editor_dir("vim", "the Vim syntax test") else { return };
    let src = dir.join("t.ccl");
    let out = dir.join("out.txt");
    std::fs::write(
        &src,
        "include standard\n// a comment\nfun sq x . x * x;\ns := \"a\" <> tostring(2.5);\nb := true & 'n < 3;\n",
    )
    .expect("write");
    // (line, column, syntax group) of a few places.
    let probes = [
        (1, 1, "cclInclude"),
        (1, 9, "cclIncludeName"),
        (2, 4, "cclComment"),
        (3, 1, "cclStorage"),
        (3, 5, "cclFunction"),
        (4, 6, "cclString"),
        (4, 10, "cclConcat"),
        (4, 22, "cclFloat"),
        (5, 6, "cclBoolean"),
        (5, 13, "cclPrimed"),
    ];
    let list: Vec<String> = probes.iter().map(|(l, c, _)| format!("[{l},{c}]")).collect();
    let script = format!(
        "for [l, c] in [{}] | call writefile([synIDattr(synID(l, c, 1), 'name')], '{}', 'a') | endfor",
        list.join(","),
        out.display()
    );
    let status = Command::new("vim")
        .args(["-Es", "-u", "NONE", "-N", "-i", "NONE"])
        .arg("-c")
        .arg(format!("set rtp^={}", editors().join("vim").display()))
        .args(["-c", "syntax on", "-c", "filetype on", "-c"])
        .arg(format!("e {}", src.display()))
        .arg("-c")
        .arg(script)
        .args(["-c", "qa!"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .expect("run vim");
    assert!(status.success(), "vim: {status}");
    let got = std::fs::read_to_string(&out).expect("vim wrote the groups");
    let got: Vec<&str> = got.lines().collect();
    let want: Vec<&str> = probes.iter().map(|p| p.2).collect();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(got, want);
}

#[test]
fn the_vscode_grammar_scopes_concatenation_and_the_package_is_complete() {
    let grammar: serde_json::Value =
        serde_json::from_str(&read("vscode/syntaxes/ccl.tmLanguage.json")).expect("the grammar is JSON");
    let patterns = grammar["repository"]["expression"]["patterns"].as_array().expect("expression patterns");
    let concat = patterns.iter().position(|p| p["match"] == "<>").expect("a pattern for <>");
    assert_eq!(patterns[concat]["name"], "keyword.operator.concatenation.string.ccl");
    // No earlier pattern takes `<>` as a comparison.
    for p in &patterns[..concat] {
        let m = p["match"].as_str().unwrap_or("");
        assert!(!m.contains("<>"), "an earlier pattern matches <>: {m}");
    }
    let package: serde_json::Value = serde_json::from_str(&read("vscode/package.json")).expect("package.json");
    assert_eq!(package["license"], "MIT");
    assert!(read("vscode/LICENSE").contains("MIT License"));
    let ignore = read("vscode/.vscodeignore");
    assert!(ignore.contains("*.vsix") && ignore.contains("node_modules/**"), "{ignore}");
    // The package is the bundle esbuild makes before `vsce package`, which needs the flag for
    // the missing repository (editors/README.md).
    assert_eq!(package["main"], "./dist/extension.js");
    let scripts = &package["scripts"];
    assert!(scripts["build"].as_str().is_some_and(|b| b.contains("esbuild") && b.contains("dist/extension.js")));
    assert_eq!(scripts["vscode:prepublish"], "npm run build");
    assert!(
        scripts["package"].as_str().is_some_and(|p| p.contains("vsce") && p.contains("--allow-missing-repository"))
    );
}

/// Neovim (Debian's is 0.7) with `editors/vim` on its runtime path starts `ccl lsp` for a `.ccl`
/// buffer by itself (`plugin/ccl.lua`) and shows the checker's diagnostics; the Vim syntax file
/// colours the buffer too.
#[test]
fn neovim_starts_the_server_and_shows_its_diagnostics() {
    let Some(dir) = editor_dir("nvim", "the Neovim test") else { return };
    let src = dir.join("t.ccl");
    let out = dir.join("out.txt");
    std::fs::write(&src, "x := 1;\ny := x + \"a\";\n").expect("write");
    let report = format!(
        "lua vim.wait(20000, function() return #vim.diagnostic.get(0) > 0 end, 50) \
         local l = {{ vim.bo.filetype, vim.bo.commentstring, \
                      vim.fn.synIDattr(vim.fn.synID(2, 8, 1), 'name') }} \
         for _, d in ipairs(vim.diagnostic.get(0)) do \
           table.insert(l, (d.lnum + 1) .. ':' .. (d.col + 1) .. ' ' .. d.message) \
         end \
         vim.fn.writefile(l, '{}')",
        out.display()
    );
    let status = Command::new("nvim")
        .args(["--headless", "-u", "NORC", "-i", "NONE", "--cmd"])
        .arg(format!("set rtp^={}", editors().join("vim").display()))
        .arg("--cmd")
        .arg(format!("let g:ccl_lsp_cmd = ['{}', 'lsp']", env!("CARGO_BIN_EXE_ccl")))
        .args(["-c", "syntax on", "-c"])
        .arg(report)
        .args(["-c", "qa!"])
        .arg(&src)
        .current_dir(&dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .expect("run nvim");
    assert!(status.success(), "nvim: {status}");
    let got = std::fs::read_to_string(&out).expect("nvim wrote its report");
    let _ = std::fs::remove_dir_all(&dir);
    let lines: Vec<&str> = got.lines().collect();
    assert_eq!(lines.first(), Some(&"ccl"), "file type: {got}");
    assert_eq!(lines.get(1), Some(&"// %s"), "comment string: {got}");
    assert_eq!(lines.get(2), Some(&"cclOperator"), "syntax group of `+`: {got}");
    assert!(lines.iter().any(|l| l.starts_with("2:10 + needs numbers")), "the server's diagnostic for line 2: {got}");
}
