//! The stdio transport of `ccl lsp`: `Content-Length` framed JSON-RPC messages, read with
//! limits. A header line longer than [`MAX_HEADER_LINE`] or a body larger than
//! [`MAX_FRAME_BYTES`] is refused before anything is allocated for it; a body that is not a
//! JSON-RPC message is skipped (its length was right, so the stream stays in step).

use lsp_server::{Connection, Message};
use std::io::{self, BufRead, Read, Write};

/// The largest message body accepted (64 MiB: a source file is at most 16 MiB, and JSON
/// escapes at most quadruple it).
pub const MAX_FRAME_BYTES: u64 = 64 << 20;

/// The longest header line accepted.
pub const MAX_HEADER_LINE: u64 = 1024;

/// Why a frame could not be read.
#[derive(Debug)]
pub enum FrameError {
    /// Reading the stream failed.
    Io(io::Error),
    /// The header is malformed (the stream cannot be resynchronised).
    Header(String),
    /// The body is not a JSON-RPC message (the stream is still in step).
    Body(String),
}

impl std::fmt::Display for FrameError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FrameError::Io(e) => write!(f, "cannot read the client's messages: {e}"),
            FrameError::Header(m) => write!(f, "bad message header: {m}"),
            FrameError::Body(m) => write!(f, "bad message body: {m}"),
        }
    }
}

/// Reads one message: `Ok(None)` at the end of the stream.
pub fn read_message(r: &mut impl BufRead) -> Result<Option<Message>, FrameError> {
    let mut length: Option<u64> = None;
    let mut first = true;
    loop {
        let mut line = Vec::new();
        r.by_ref().take(MAX_HEADER_LINE + 1).read_until(b'\n', &mut line).map_err(FrameError::Io)?;
        if line.is_empty() {
            return if first { Ok(None) } else { Err(FrameError::Header("the stream ended in a header".into())) };
        }
        first = false;
        if line.len() as u64 > MAX_HEADER_LINE {
            return Err(FrameError::Header(format!("a header line is longer than {MAX_HEADER_LINE} bytes")));
        }
        let Ok(text) = std::str::from_utf8(&line) else {
            return Err(FrameError::Header("a header line is not UTF-8".into()));
        };
        let text = text.trim_end_matches(['\r', '\n']);
        if text.is_empty() {
            break;
        }
        let Some((name, value)) = text.split_once(':') else {
            return Err(FrameError::Header(format!("'{}' is not NAME: VALUE", ccl_lang::diagnostic::clip(text, 40))));
        };
        if name.trim().eq_ignore_ascii_case("Content-Length") {
            let v = value.trim();
            let n: u64 = v.parse().map_err(|_| {
                FrameError::Header(format!("Content-Length '{}' is not a number", ccl_lang::diagnostic::clip(v, 20)))
            })?;
            length = Some(n);
        }
    }
    let Some(n) = length else {
        return Err(FrameError::Header("no Content-Length".into()));
    };
    if n > MAX_FRAME_BYTES {
        return Err(FrameError::Header(format!("Content-Length {n} is larger than {MAX_FRAME_BYTES}")));
    }
    let mut body = Vec::new();
    r.by_ref().take(n).read_to_end(&mut body).map_err(FrameError::Io)?;
    if body.len() as u64 != n {
        return Err(FrameError::Header(format!("the stream ended {} bytes into a {n}-byte body", body.len())));
    }
    serde_json::from_slice(&body).map(Some).map_err(|e| FrameError::Body(e.to_string()))
}

/// Serves `serve` over stdin and stdout through [`read_message`]; returns the exit status: 0,
/// 65 when the client sent a frame that cannot be read (after the server has answered what came
/// before it), 74 when stdin cannot be read.
pub fn serve_stdio(serve: impl FnOnce(Connection) -> Result<(), String>) -> i32 {
    let (server, client) = Connection::memory();
    let (to_server, from_server) = (client.sender, client.receiver);
    // The reader's verdict is sent before its end of the channel closes, so it is there when
    // the server stops for want of messages.
    let (verdict, verdict_rx) = std::sync::mpsc::channel();
    let reader = std::thread::Builder::new().name("ccl-lsp-reader".into()).spawn(move || {
        let stdin = io::stdin();
        let mut input = stdin.lock();
        let r = loop {
            match read_message(&mut input) {
                Ok(Some(msg)) => {
                    let exit = matches!(&msg, Message::Notification(n) if n.method == "exit");
                    if to_server.send(msg).is_err() || exit {
                        break Ok(());
                    }
                }
                Ok(None) => break Ok(()),
                Err(FrameError::Body(e)) => eprintln!("ccl lsp: skipped a message that is not JSON-RPC: {e}"),
                Err(e) => break Err(e),
            }
        };
        let _ = verdict.send(r);
        drop(to_server);
    });
    let writer = std::thread::Builder::new().name("ccl-lsp-writer".into()).spawn(move || {
        let stdout = io::stdout();
        let mut out = stdout.lock();
        for msg in from_server {
            if msg.write(&mut out).and_then(|()| out.flush()).is_err() {
                break;
            }
        }
    });
    let (Ok(_reader), Ok(writer)) = (reader, writer) else {
        eprintln!("ccl lsp: cannot start the transport threads");
        return 71;
    };
    let result = serve(server);
    let _ = writer.join();
    let read = verdict_rx.try_recv().unwrap_or(Ok(()));
    match (result, read) {
        (_, Err(FrameError::Io(e))) => {
            eprintln!("ccl lsp: cannot read the client's messages: {e}");
            74
        }
        (_, Err(e)) => {
            eprintln!("ccl lsp: {e}");
            65
        }
        (Ok(()), Ok(())) => 0,
        (Err(e), Ok(())) => {
            eprintln!("ccl lsp: {e}");
            1
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(bytes: &[u8]) -> Result<Option<Message>, FrameError> {
        read_message(&mut io::BufReader::new(bytes))
    }

    #[test]
    fn a_huge_content_length_is_refused_without_allocating() {
        let e = read(b"Content-Length: 9000000000000000000\r\n\r\n{}").unwrap_err();
        assert!(matches!(&e, FrameError::Header(m) if m.contains("larger than")), "{e}");
        let e = read(&[b'x'; 5000]).unwrap_err();
        assert!(matches!(&e, FrameError::Header(m) if m.contains("longer than")), "{e}");
        assert!(matches!(read(b"Content-Length: 12\r\n\r\n{}"), Err(FrameError::Header(_))));
        assert!(matches!(read(b"Content-Length: x\r\n\r\n"), Err(FrameError::Header(_))));
        assert!(matches!(read(b"\r\n"), Err(FrameError::Header(_))));
    }

    #[test]
    fn messages_are_read_in_turn_and_a_bad_body_is_skipped() {
        let a = r#"{"jsonrpc":"2.0","method":"initialized","params":{}}"#;
        let text = format!("Content-Length: 2\r\n\r\n{{]Content-Length: {}\r\n\r\n{a}", a.len());
        let mut r = io::BufReader::new(text.as_bytes());
        assert!(matches!(read_message(&mut r), Err(FrameError::Body(_))));
        assert!(matches!(read_message(&mut r), Ok(Some(Message::Notification(_)))));
        assert!(matches!(read_message(&mut r), Ok(None)));
    }
}
