//! End to end: `ccl lsp` as a child process, spoken to in JSON-RPC over its stdin and stdout.

use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

const TIMEOUT: Duration = Duration::from_secs(30);

struct Lsp {
    child: Child,
    stdin: ChildStdin,
    messages: Receiver<Value>,
    next_id: i64,
    notifications: Vec<Value>,
}

fn read_message(r: &mut impl BufRead) -> Option<Value> {
    let mut len = None;
    loop {
        let mut line = String::new();
        if r.read_line(&mut line).ok()? == 0 {
            return None;
        }
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some(v) = line.strip_prefix("Content-Length:") {
            len = v.trim().parse::<usize>().ok();
        }
    }
    let mut body = vec![0; len?];
    r.read_exact(&mut body).ok()?;
    serde_json::from_slice(&body).ok()
}

impl Lsp {
    fn start() -> Lsp {
        let mut child = Command::new(env!("CARGO_BIN_EXE_ccl"))
            .arg("lsp")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start ccl lsp");
        let stdin = child.stdin.take().expect("stdin");
        let mut stdout = BufReader::new(child.stdout.take().expect("stdout"));
        let (tx, messages) = channel();
        std::thread::spawn(move || {
            while let Some(m) = read_message(&mut stdout) {
                if tx.send(m).is_err() {
                    break;
                }
            }
        });
        Lsp { child, stdin, messages, next_id: 0, notifications: Vec::new() }
    }

    fn send(&mut self, msg: Value) {
        let body = msg.to_string();
        write!(self.stdin, "Content-Length: {}\r\n\r\n{body}", body.len()).expect("write");
        self.stdin.flush().expect("flush");
    }

    fn request(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        self.send(json!({ "jsonrpc": "2.0", "id": id, "method": method, "params": params }));
        loop {
            let m = self.messages.recv_timeout(TIMEOUT).unwrap_or_else(|_| panic!("no answer to {method}"));
            if m["id"] == id {
                assert!(m.get("error").is_none(), "{method}: {m}");
                return m["result"].clone();
            }
            self.notifications.push(m);
        }
    }

    fn notify(&mut self, method: &str, params: Value) {
        self.send(json!({ "jsonrpc": "2.0", "method": method, "params": params }));
    }

    fn diagnostics(&mut self, uri: &str) -> Vec<Value> {
        loop {
            if let Some(i) = self
                .notifications
                .iter()
                .position(|n| n["method"] == "textDocument/publishDiagnostics" && n["params"]["uri"] == uri)
            {
                let n = self.notifications.remove(i);
                return n["params"]["diagnostics"].as_array().cloned().unwrap_or_default();
            }
            let m = self.messages.recv_timeout(TIMEOUT).expect("diagnostics");
            self.notifications.push(m);
        }
    }

    fn at(&mut self, method: &str, uri: &str, (line, character): (u32, u32)) -> Value {
        self.request(
            method,
            json!({ "textDocument": { "uri": uri }, "position": { "line": line, "character": character } }),
        )
    }

    fn stop(mut self) {
        self.request("shutdown", Value::Null);
        self.notify("exit", Value::Null);
        let deadline = Instant::now() + TIMEOUT;
        loop {
            if let Some(status) = self.child.try_wait().expect("wait") {
                assert!(status.success(), "ccl lsp exited with {status}");
                return;
            }
            if Instant::now() > deadline {
                let _ = self.child.kill();
                panic!("ccl lsp did not exit");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// Line and UTF-16 column of the first occurrence of `needle`, plus `skip` characters.
fn pos_of(text: &str, needle: &str, skip: usize) -> (u32, u32) {
    let at = text.find(needle).expect("needle") + skip;
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    (text[..at].matches('\n').count() as u32, text[line_start..at].encode_utf16().count() as u32)
}

fn file_uri(p: &std::path::Path) -> String {
    let mut s = String::from("file://");
    for b in p.to_string_lossy().bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            s.push(b as char);
        } else {
            s.push_str(&format!("%{b:02X}"));
        }
    }
    s
}

fn range(v: &Value) -> [u64; 4] {
    let r = &v["range"];
    [&r["start"]["line"], &r["start"]["character"], &r["end"]["line"], &r["end"]["character"]]
        .map(|x| x.as_u64().expect("number"))
}

#[test]
fn ccl_lsp_speaks_json_rpc_over_stdio() {
    let dir = std::env::temp_dir().join(format!("ccl-lsp-e2e-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let dir = std::fs::canonicalize(&dir).expect("canonical");
    let lib = "include standard\nprogram ticker(n) := {\n    t := n;\n    t > 0 : { t := t - 1, print(t) }\n};\n";
    let main = "include lib\ncount := 10;\nlabel := \"ü\" <> count;\nprogram main() := ticker(count);\n";
    std::fs::write(dir.join("lib.ccl"), lib).expect("write lib");
    std::fs::write(dir.join("main.ccl"), main).expect("write main");
    let uri = file_uri(&dir.join("main.ccl"));

    let mut lsp = Lsp::start();
    let init = lsp.request("initialize", json!({ "processId": null, "rootUri": null, "capabilities": {} }));
    assert_eq!(init["serverInfo"]["name"], "ccl", "{init}");
    lsp.notify("initialized", json!({}));

    // A type error, at the right range (UTF-16 columns: `ü` is one unit).
    lsp.notify(
        "textDocument/didOpen",
        json!({ "textDocument": { "uri": uri, "languageId": "ccl", "version": 1, "text": main } }),
    );
    let diags = lsp.diagnostics(&uri);
    assert_eq!(diags.len(), 1, "{diags:?}");
    let (l, c) = pos_of(main, "count;", 0);
    assert_eq!(range(&diags[0]), [l as u64, c as u64, l as u64, c as u64 + 5], "{diags:?}");

    // Hover a variable.
    let h = lsp.at("textDocument/hover", &uri, pos_of(main, "count);", 2));
    assert!(h["contents"]["value"].as_str().unwrap_or("").contains("count : integer"), "{h}");

    // Go to a program's definition across the include.
    let d = lsp.at("textDocument/definition", &uri, pos_of(main, "ticker(", 1));
    assert_eq!(d["uri"], file_uri(&dir.join("lib.ccl")), "{d}");
    assert_eq!(range(&d), [1, 8, 1, 14]);

    // Complete a prefix.
    let typed = format!("{main}tic");
    lsp.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": uri, "version": 2 }, "contentChanges": [{ "text": typed }] }),
    );
    lsp.diagnostics(&uri);
    let items = lsp.at("textDocument/completion", &uri, (4, 3)); // after `tic` on the last line
    let labels: Vec<&str> = items.as_array().expect("items").iter().filter_map(|i| i["label"].as_str()).collect();
    assert!(labels.contains(&"ticker"), "{labels:?}");

    // Format the document.
    lsp.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": uri, "version": 3 }, "contentChanges": [{ "text": "x:=1+2" }] }),
    );
    lsp.diagnostics(&uri);
    let edits = lsp.request(
        "textDocument/formatting",
        json!({ "textDocument": { "uri": uri }, "options": { "tabSize": 4, "insertSpaces": true } }),
    );
    assert_eq!(edits[0]["newText"], "x := 1 + 2;\n", "{edits}");

    lsp.stop();
    let _ = std::fs::remove_dir_all(&dir);
}
