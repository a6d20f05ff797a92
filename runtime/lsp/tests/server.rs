//! The language server driven in-process over an in-memory connection with real LSP messages.

use ccl_lsp::Connection;
use lsp_server::{Message, Notification, Request, RequestId};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::time::Duration;

const TIMEOUT: Duration = Duration::from_secs(20);

struct Client {
    conn: Connection,
    server: Option<std::thread::JoinHandle<Result<(), String>>>,
    next_id: i32,
    notifications: Vec<Notification>,
}

impl Client {
    fn start() -> Client {
        let (server, conn) = Connection::memory();
        let handle = std::thread::Builder::new()
            .stack_size(256 << 20)
            .spawn(move || ccl_lsp::serve(server))
            .expect("spawn the server");
        let mut c = Client { conn, server: Some(handle), next_id: 0, notifications: Vec::new() };
        let init = c.request("initialize", json!({ "capabilities": {}, "processId": null, "rootUri": null }));
        assert!(init["capabilities"]["hoverProvider"].as_bool().unwrap_or(false), "{init}");
        c.notify("initialized", json!({}));
        c
    }

    fn request(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = RequestId::from(self.next_id);
        self.conn.sender.send(Request::new(id.clone(), method.into(), params).into()).expect("send");
        loop {
            match self.conn.receiver.recv_timeout(TIMEOUT).unwrap_or_else(|_| panic!("no answer to {method}")) {
                Message::Response(r) if r.id == id => match r.response_result {
                    Ok(v) => return v,
                    Err(e) => panic!("{method} failed: {}", e.message),
                },
                Message::Notification(n) => self.notifications.push(n),
                _ => {}
            }
        }
    }

    fn notify(&mut self, method: &str, params: Value) {
        self.conn.sender.send(Notification::new(method.into(), params).into()).expect("send");
    }

    /// The next diagnostics published for `uri`.
    fn diagnostics(&mut self, uri: &str) -> Vec<Value> {
        loop {
            if let Some(i) = self
                .notifications
                .iter()
                .position(|n| n.method == "textDocument/publishDiagnostics" && n.params["uri"] == uri)
            {
                let n = self.notifications.remove(i);
                return n.params["diagnostics"].as_array().cloned().unwrap_or_default();
            }
            match self.conn.receiver.recv_timeout(TIMEOUT).expect("diagnostics") {
                Message::Notification(n) => self.notifications.push(n),
                other => panic!("unexpected {other:?}"),
            }
        }
    }

    fn open(&mut self, uri: &str, text: &str) -> Vec<Value> {
        let doc = json!({ "uri": uri, "languageId": "ccl", "version": 1, "text": text });
        self.notify("textDocument/didOpen", json!({ "textDocument": doc }));
        self.diagnostics(uri)
    }

    fn change(&mut self, uri: &str, version: i32, text: &str) -> Vec<Value> {
        let params =
            json!({ "textDocument": { "uri": uri, "version": version }, "contentChanges": [{ "text": text }] });
        self.notify("textDocument/didChange", params);
        self.diagnostics(uri)
    }

    fn at(&mut self, method: &str, uri: &str, line: u32, character: u32) -> Value {
        let params = json!({ "textDocument": { "uri": uri }, "position": { "line": line, "character": character } });
        self.request(method, params)
    }

    fn stop(mut self) {
        self.request("shutdown", Value::Null);
        self.notify("exit", Value::Null);
        let h = self.server.take().expect("running");
        h.join().expect("server thread").expect("server result");
    }
}

/// A fresh directory for one test's files.
fn workdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ccl-lsp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    std::fs::canonicalize(&d).expect("canonical")
}

fn uri(p: &Path) -> String {
    ccl_lsp::uri::from_path(p).expect("uri").as_str().to_string()
}

fn range(v: &Value) -> (u64, u64, u64, u64) {
    let r = &v["range"];
    let n = |x: &Value| x.as_u64().expect("number");
    (n(&r["start"]["line"]), n(&r["start"]["character"]), n(&r["end"]["line"]), n(&r["end"]["character"]))
}

/// Line and UTF-16 column of the `nth` character of the first occurrence of `needle`.
fn pos_of(text: &str, needle: &str, nth: usize) -> (u32, u32) {
    let at = text.find(needle).expect("needle") + needle.char_indices().nth(nth).expect("nth").0;
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let line = text[..at].matches('\n').count() as u32;
    (line, text[line_start..at].encode_utf16().count() as u32)
}

fn hover_text(h: &Value) -> String {
    h["contents"]["value"].as_str().unwrap_or_default().to_string()
}

const LIB: &str = "include standard\n\n// A worker counts down.\nprogram worker(n) := {\n    x := n;\n    x > 0 : { x := x - 1 }\n};\n";

const MAIN: &str = "include lib\nx := 1;\ny := \"é😀\" <> x;\nfun twice f v . f (f v);\nprogram main() := worker(x) + { z := twice (lambda k . k + 1) x; true : { z := z + 1 } };\n";

#[test]
fn diagnostics_hover_definition_completion_symbols_and_formatting() {
    let dir = workdir("main");
    std::fs::write(dir.join("lib.ccl"), LIB).unwrap();
    let main = dir.join("main.ccl");
    std::fs::write(&main, MAIN).unwrap();
    let main_uri = uri(&main);
    let mut c = Client::start();

    // The type error, at the right UTF-16 range (é is one unit, 😀 two).
    let diags = c.open(&main_uri, MAIN);
    assert_eq!(diags.len(), 1, "{diags:?}");
    assert!(diags[0]["message"].as_str().unwrap().contains("<> joins strings"), "{diags:?}");
    assert_eq!(range(&diags[0]), (2, 14, 2, 15));
    assert_eq!(diags[0]["severity"], 1);

    // Hover a variable: its inferred type.
    let (l, ch) = pos_of(MAIN, ". f (f v)", 2);
    let h = c.at("textDocument/hover", &main_uri, l, ch);
    assert!(hover_text(&h).contains("f : 'a -> 'a"), "{h}");
    // Between a fun's parameters and its body: the type of the rest of the function.
    let (l, ch) = pos_of(MAIN, ". f (f v)", 0);
    let h = c.at("textDocument/hover", &main_uri, l, ch);
    assert!(hover_text(&h).contains("'a -> 'a"), "{h}");
    let (l, ch) = pos_of(MAIN, "z := z + 1", 5);
    let h = c.at("textDocument/hover", &main_uri, l, ch);
    assert!(hover_text(&h).contains("z : integer"), "{h}");
    let (l, ch) = pos_of(MAIN, "k + 1", 0);
    let h = c.at("textDocument/hover", &main_uri, l, ch + 2); // the `+`
    assert!(hover_text(&h).contains("integer"), "{h}");

    // Go to a program's definition across the include.
    let (l, ch) = pos_of(MAIN, "worker(x)", 3);
    let d = c.at("textDocument/definition", &main_uri, l, ch);
    assert_eq!(d["uri"], uri(&dir.join("lib.ccl")), "{d}");
    assert_eq!(range(&d), (3, 8, 3, 14));
    // ... to the include target, and to a parameter.
    let d = c.at("textDocument/definition", &main_uri, 0, 9);
    assert_eq!(d["uri"], uri(&dir.join("lib.ccl")), "{d}");
    let (l, ch) = pos_of(MAIN, "v);", 0);
    let d = c.at("textDocument/definition", &main_uri, l, ch);
    assert_eq!(d["uri"], main_uri.as_str());
    assert_eq!(range(&d), (3, 12, 3, 13), "{d}");

    // Complete a prefix: a program from the include, a library function, a keyword.
    let text2 = format!("{MAIN}wor");
    c.change(&main_uri, 2, &text2);
    let items = c.at("textDocument/completion", &main_uri, 5, 3);
    let labels: Vec<&str> = items.as_array().unwrap().iter().map(|i| i["label"].as_str().unwrap()).collect();
    assert!(labels.contains(&"worker"), "{labels:?}");
    let text3 = format!("{MAIN}pr");
    c.change(&main_uri, 3, &text3);
    let items = c.at("textDocument/completion", &main_uri, 5, 2);
    let labels: Vec<&str> = items.as_array().unwrap().iter().map(|i| i["label"].as_str().unwrap()).collect();
    assert!(labels.contains(&"print") && labels.contains(&"program"), "{labels:?}");

    // Symbols of the document.
    c.change(&main_uri, 4, MAIN);
    let syms = c.request("textDocument/documentSymbol", json!({ "textDocument": { "uri": main_uri } }));
    let names: Vec<&str> = syms.as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["x", "y", "twice", "main"]);

    // Formatting through the formatter.
    let messy = "x:=1;y  :=x+2";
    c.change(&main_uri, 5, messy);
    let edits = c.request(
        "textDocument/formatting",
        json!({ "textDocument": { "uri": main_uri }, "options": { "tabSize": 4, "insertSpaces": true } }),
    );
    assert_eq!(edits[0]["newText"], "x := 1;\ny := x + 2;\n", "{edits}");
    assert_eq!(range(&edits[0]), (0, 0, 0, 13));

    c.stop();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn diagnostics_are_the_ones_ccl_check_gives() {
    let dir = workdir("same");
    let path = dir.join("p.ccl");
    let text =
        "include standard\nx := 1 = \"one\";\nz := x;\nq := nothere + 1;\nprogram p() := { a := 1; a : { a := 2 } };\n";
    std::fs::write(&path, text).unwrap();
    let opts = ccl_runtime::session::SessionOptions { use_ccl_path: true, ..Default::default() };
    let (_, want) = ccl_runtime::check::check_file(&path, &opts);
    let mut c = Client::start();
    let got = c.open(&uri(&path), text);
    let got: Vec<&str> = got.iter().map(|d| d["message"].as_str().unwrap().lines().next().unwrap()).collect();
    let want: Vec<&str> = want.iter().map(|d| d.message.as_str()).collect();
    assert_eq!(got, want);
    c.stop();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_error_in_an_included_file_is_shown_on_the_include() {
    let dir = workdir("inc");
    std::fs::write(dir.join("bad.ccl"), "x := 1;\ny := x + \"s\";\n").unwrap();
    let main = dir.join("m.ccl");
    let text = "// uses bad\ninclude bad\nz := 2;\n";
    let mut c = Client::start();
    let diags = c.open(&uri(&main), text);
    assert_eq!(diags.len(), 1, "{diags:?}");
    assert_eq!(range(&diags[0]), (1, 0, 1, 11));
    let related = &diags[0]["relatedInformation"][0];
    assert_eq!(related["location"]["uri"], uri(&dir.join("bad.ccl")), "{diags:?}");
    c.stop();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unsaved_text_is_used_and_any_input_is_survived() {
    let mut c = Client::start();
    let u = "untitled:Untitled-1";
    let inputs = [
        "x := 1; x := \"a\";",
        "program p( := {",
        "/* never closed",
        "\"open string",
        &"(".repeat(5000),
        &format!("x := {};", vec!["1"; 3000].join(" + ")),
        "x := 1 $ 2;\u{0}\u{feff}é",
        "include nothere\n",
        "program main() := main();",
        "",
    ];
    for (i, text) in inputs.iter().enumerate() {
        let diags = if i == 0 { c.open(u, text) } else { c.change(u, i as i32 + 1, text) };
        if i == 0 {
            assert_eq!(diags.len(), 1, "{diags:?}");
        }
        let len = text.lines().count() as u32;
        for line in [0, len / 2, len + 3] {
            for ch in [0, 1, 7, 500] {
                c.at("textDocument/hover", u, line, ch);
                c.at("textDocument/definition", u, line, ch);
                c.at("textDocument/completion", u, line, ch);
            }
        }
        c.request("textDocument/documentSymbol", json!({ "textDocument": { "uri": u } }));
        c.request(
            "textDocument/formatting",
            json!({ "textDocument": { "uri": u }, "options": { "tabSize": 4, "insertSpaces": true } }),
        );
    }
    // Requests about documents that are not open get empty answers, not errors.
    assert_eq!(c.at("textDocument/hover", "file:///nowhere.ccl", 0, 0), Value::Null);
    c.stop();
}

#[test]
fn completion_of_fields_includes_and_library_names() {
    let dir = workdir("fields");
    std::fs::write(dir.join("helpers.ccl"), "fun helper x . x;\n").unwrap();
    std::fs::write(dir.join("notes.txt"), "").unwrap();
    let main = dir.join("main.ccl");
    let u = uri(&main);
    let labels = |items: &Value| -> Vec<String> {
        items.as_array().unwrap().iter().map(|i| i["label"].as_str().unwrap().to_string()).collect()
    };
    let mut c = Client::start();
    let base = "r := [ size := 1, inner := [ depth := 2 ], sum := 3.5 ];\n";
    c.open(&u, base);

    // After `r.` (which does not parse yet): the record's fields, with their types.
    c.change(&u, 2, &format!("{base}x := r."));
    let items = c.at("textDocument/completion", &u, 1, 7);
    assert_eq!(labels(&items), ["size", "inner", "sum"], "{items}");
    assert_eq!(items[0]["detail"], "integer", "{items}");
    c.change(&u, 3, &format!("{base}x := r.inner.d"));
    assert_eq!(labels(&c.at("textDocument/completion", &u, 1, 15)), ["depth"]);
    c.change(&u, 4, &format!("{base}x := r.s"));
    assert_eq!(labels(&c.at("textDocument/completion", &u, 1, 8)), ["size", "sum"]);

    // After `include`: libraries and `.ccl` files only.
    c.change(&u, 5, &format!("include \n{base}"));
    let got = labels(&c.at("textDocument/completion", &u, 0, 8));
    assert!(got.iter().any(|l| l == "standard") && got.iter().any(|l| l == "helpers.ccl"), "{got:?}");
    assert!(!got.iter().any(|l| l.ends_with(".txt")), "{got:?}");

    // A name of a library that is not included: choosing it adds the include, after the last
    // one; its signature spells integer as inferred types do.
    let text = format!("include helpers\n{base}x := bus_no");
    c.change(&u, 6, &text);
    let items = c.at("textDocument/completion", &u, 2, 11);
    let item = items.as_array().unwrap().iter().find(|i| i["label"] == "bus_node").expect("bus_node offered");
    let edit = &item["additionalTextEdits"][0];
    assert_eq!(edit["newText"], "include bus\n", "{item}");
    assert_eq!(range(edit), (1, 0, 1, 0), "{item}");
    let detail = item["detail"].as_str().unwrap();
    assert!(detail.contains("integer") && !detail.contains("int ") && !detail.contains("int)"), "{detail}");
    // Once included, the same name needs no edit.
    let text = format!("include bus\n{base}x := bus_no");
    c.change(&u, 7, &text);
    let items = c.at("textDocument/completion", &u, 2, 11);
    let item = items.as_array().unwrap().iter().find(|i| i["label"] == "bus_node").expect("bus_node offered");
    assert!(item.get("additionalTextEdits").is_none_or(|e| e.is_null()), "{item}");

    c.stop();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn semantic_tokens_colour_names_by_what_they_name() {
    let mut c = Client::start();
    let init_types = {
        // The legend, from the capabilities of a fresh handshake, gives each index its name.
        let caps = ccl_lsp::server::capabilities();
        let v = serde_json::to_value(caps).unwrap();
        v["semanticTokensProvider"]["legend"]["tokenTypes"].as_array().unwrap().clone()
    };
    let u = "untitled:semantic";
    let text = "include standard\nfun sq x . x * x;\n/* a\nb */ y := sq 2 <> \"é\";\nprogram p(n) := { i := n };\nr := [ f := 1 ];\nz := r.f;\n";
    c.open(u, text);
    let res = c.request("textDocument/semanticTokens/full", json!({ "textDocument": { "uri": u } }));
    let data: Vec<u64> = res["data"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
    assert_eq!(data.len() % 5, 0);
    let (mut line, mut col) = (0, 0);
    let mut toks = Vec::new();
    for d in data.chunks(5) {
        if d[0] > 0 {
            line += d[0];
            col = d[1];
        } else {
            col += d[1];
        }
        toks.push((line, col, d[2], init_types[d[3] as usize].as_str().unwrap().to_string()));
    }
    let at = |l: u64, c: u64| toks.iter().find(|t| t.0 == l && t.1 == c).map(|t| (t.2, t.3.as_str()));
    assert_eq!(at(0, 0), Some((7, "keyword")));
    assert_eq!(at(0, 8), Some((8, "namespace")), "{toks:?}");
    assert_eq!(at(1, 4), Some((2, "function")));
    assert_eq!(at(1, 7), Some((1, "parameter")));
    assert_eq!(at(1, 13), Some((1, "operator")));
    // A comment over two lines: one token a line.
    assert_eq!(at(2, 0), Some((4, "comment")));
    assert_eq!(at(3, 0), Some((4, "comment")));
    assert_eq!(at(3, 5), Some((1, "variable")));
    assert_eq!(at(3, 10), Some((2, "function")));
    assert_eq!(at(3, 13), Some((1, "number")));
    // UTF-16 lengths: "é" is 3 units with its quotes.
    assert_eq!(at(3, 18), Some((3, "string")), "{toks:?}");
    assert_eq!(at(4, 8), Some((1, "namespace")));
    assert_eq!(at(4, 10), Some((1, "parameter")));
    assert_eq!(at(6, 7), Some((1, "property")), "{toks:?}");
    c.stop();
}

#[test]
fn a_sharing_group_has_hover_definition_and_a_symbol() {
    let dir = workdir("groups");
    let main = dir.join("main.ccl");
    let text = "sharing g := a, b;\nprogram p() := { a := 1; b := 2; } + { needs a, b; } sharing g;\n";
    std::fs::write(&main, text).unwrap();
    let main_uri = uri(&main);
    let mut c = Client::start();
    let diags = c.open(&main_uri, text);
    assert!(diags.is_empty(), "{diags:?}");
    let (l, ch) = pos_of(text, "g;", 0);
    let h = c.at("textDocument/hover", &main_uri, l, ch);
    assert!(hover_text(&h).contains("sharing g := a, b"), "{h}");
    let d = c.at("textDocument/definition", &main_uri, l, ch);
    assert_eq!(range(&d), (0, 8, 0, 9), "{d}");
    let syms = c.request("textDocument/documentSymbol", json!({ "textDocument": { "uri": main_uri } }));
    let names: Vec<&str> = syms.as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["g", "p"]);
    c.stop();
    let _ = std::fs::remove_dir_all(&dir);
}
