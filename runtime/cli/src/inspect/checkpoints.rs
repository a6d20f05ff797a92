//! Checkpoints: parked copies of the inspecting process, one every `--checkpoint-every` ticks,
//! that `:back` wakes (see the parent module for the design), and standard input read without
//! buffering so that a woken copy goes on at exactly the next line.

use nix::poll::{PollFd, PollFlags, PollTimeout, poll};
use nix::unistd::{ForkResult, Pid, fork, pipe};
use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::{AsFd, OwnedFd};

use super::MAX_CHECKPOINTS;

/// What a checkpoint is told: go on as the live process at `target` inspecting `slot`, or exit.
#[derive(Clone, Copy)]
pub(super) struct Wake {
    pub(super) target: u64,
    pub(super) slot: usize,
}

std::thread_local! {
    /// The session-wide pipes, for the end of the live process (see [`Shared::finish`]).
    pub(super) static CHECKPOINT_STATE: std::cell::RefCell<Option<Shared>> = const { std::cell::RefCell::new(None) };
}

/// Pipes every process of one inspection shares.
pub(super) struct Shared {
    /// This is the first process (the one the shell waits for).
    root: bool,
    /// Held open only by the first process: checkpoints exit when it is closed.
    alive_w: Option<OwnedFd>,
    /// The live process's exit status, for the first process.
    status_r: OwnedFd,
    status_w: OwnedFd,
    /// Each new live process writes its pid here, for the first process to watch.
    live_r: OwnedFd,
    live_w: OwnedFd,
}

impl Shared {
    /// Ends the live process: the first one returns `code`; a copy hands it to the first one
    /// and exits.
    pub(super) fn finish(self, code: i32) -> i32 {
        if self.root {
            return code;
        }
        let _ = nix::unistd::write(self.status_w.as_fd(), &[code.clamp(0, 255) as u8]);
        let _ = std::io::stdout().flush();
        std::process::exit(code)
    }
}

struct Checkpoint {
    tick: u64,
    /// Where it is told what to do.
    w: File,
}

pub(super) struct Checkpoints {
    pub(super) every: u64,
    list: Vec<Checkpoint>,
    alive_r: OwnedFd,
}

impl Checkpoints {
    pub(super) fn new(every: u64) -> nix::Result<Checkpoints> {
        let (alive_r, alive_w) = pipe()?;
        let (status_r, status_w) = pipe()?;
        let (live_r, live_w) = pipe()?;
        CHECKPOINT_STATE.with(|s| {
            *s.borrow_mut() = Some(Shared { root: true, alive_w: Some(alive_w), status_r, status_w, live_r, live_w })
        });
        Ok(Checkpoints { every, list: Vec::new(), alive_r })
    }

    /// Parks a checkpoint at `tick` (unless one exists); `Some` in the copy that a later
    /// `:back` wakes, with what it must do.
    pub(super) fn take(&mut self, tick: u64) -> Option<Wake> {
        if self.list.iter().any(|c| c.tick == tick) {
            return None;
        }
        if self.list.len() >= MAX_CHECKPOINTS {
            self.thin();
            if !tick.is_multiple_of(self.every) {
                return None;
            }
        }
        let _ = std::io::stdout().flush();
        let _ = std::io::stderr().flush();
        let (r, w) = pipe().ok()?;
        // SAFETY: the simulation runs on this one thread (the ctrlc handler's thread, if
        // any, is not needed by the child: a checkpoint only waits, and a live copy reads
        // Ctrl-C from the terminal as a key).
        match unsafe { fork() } {
            Ok(ForkResult::Parent { .. }) => {
                drop(r);
                self.list.push(Checkpoint { tick, w: File::from(w) });
                None
            }
            Ok(ForkResult::Child) => {
                CHECKPOINT_STATE.with(|s| {
                    if let Some(st) = s.borrow_mut().as_mut() {
                        st.alive_w = None;
                    }
                });
                let wake = self.park(r);
                // This copy is the live process now, at `tick`; it keeps itself parked (in
                // the process it forked from) for the next `:back`.
                self.list.push(Checkpoint { tick, w: File::from(w) });
                Some(wake)
            }
            Err(_) => None,
        }
    }

    /// Doubles the spacing and lets every checkpoint off the new grid exit.
    fn thin(&mut self) {
        self.every = self.every.saturating_mul(2);
        let every = self.every;
        for c in self.list.iter_mut().filter(|c| !c.tick.is_multiple_of(every)) {
            let _ = c.w.write_all(&quit_message());
        }
        self.list.retain(|c| c.tick.is_multiple_of(every));
    }

    /// Waits as a checkpoint: exits when told to or when the first process ends; when woken,
    /// forks the live copy and returns in it.
    pub(super) fn park(&mut self, r: OwnedFd) -> Wake {
        // A woken copy that ends is reaped without waiting for it.
        // SAFETY: setting SIGCHLD to ignored installs no handler code.
        unsafe {
            let _ = nix::sys::signal::signal(nix::sys::signal::Signal::SIGCHLD, nix::sys::signal::SigHandler::SigIgn);
        }
        let mut r = File::from(r);
        loop {
            let ready = {
                let mut fds =
                    [PollFd::new(r.as_fd(), PollFlags::POLLIN), PollFd::new(self.alive_r.as_fd(), PollFlags::POLLIN)];
                match poll(&mut fds, PollTimeout::NONE) {
                    Ok(_) => {
                        let alive_gone = fds[1].revents().is_some_and(|e| !e.is_empty());
                        let told = fds[0].revents().is_some_and(|e| !e.is_empty());
                        if alive_gone && !told {
                            std::process::exit(0);
                        }
                        told
                    }
                    Err(nix::errno::Errno::EINTR) => false,
                    Err(_) => std::process::exit(0),
                }
            };
            if !ready {
                continue;
            }
            let mut msg = [0u8; 24];
            if r.read_exact(&mut msg).is_err() {
                std::process::exit(0);
            }
            let word = |i: usize| u64::from_le_bytes(msg[i * 8..i * 8 + 8].try_into().unwrap_or([0; 8]));
            if word(0) != WAKE {
                std::process::exit(0);
            }
            let wake = Wake { target: word(1), slot: word(2) as usize };
            // SAFETY: as in `take`: one thread.
            match unsafe { fork() } {
                Ok(ForkResult::Child) => {
                    // SAFETY: restores the default disposition; no handler code.
                    unsafe {
                        let _ = nix::sys::signal::signal(
                            nix::sys::signal::Signal::SIGCHLD,
                            nix::sys::signal::SigHandler::SigDfl,
                        );
                    }
                    CHECKPOINT_STATE.with(|s| {
                        if let Some(st) = s.borrow_mut().as_mut() {
                            st.root = false;
                            let pid = nix::unistd::getpid().as_raw().to_le_bytes();
                            let _ = nix::unistd::write(st.live_w.as_fd(), &pid);
                        }
                    });
                    return wake;
                }
                Ok(ForkResult::Parent { .. }) => continue,
                Err(_) => continue,
            }
        }
    }

    /// Wakes the latest checkpoint at or before `target`; the first process then waits for
    /// the end, any other exits.
    pub(super) fn wake(&mut self, target: u64, slot: usize) -> Result<(), String> {
        let Some(i) = self.list.iter().rposition(|c| c.tick <= target) else {
            return Err("no checkpoint at or before that tick".into());
        };
        let mut msg = Vec::with_capacity(24);
        msg.extend_from_slice(&WAKE.to_le_bytes());
        msg.extend_from_slice(&target.to_le_bytes());
        msg.extend_from_slice(&(slot as u64).to_le_bytes());
        self.list[i]
            .w
            .write_all(&msg)
            .map_err(|e| format!("the checkpoint at tick {} is gone ({e})", self.list[i].tick))?;
        // Later checkpoints belong to this timeline only: they exit.
        for c in &mut self.list[i + 1..] {
            let _ = c.w.write_all(&quit_message());
        }
        let _ = std::io::stdout().flush();
        let shared = CHECKPOINT_STATE.with(|s| s.borrow_mut().take());
        match shared {
            Some(st) if st.root => std::process::exit(wait_for_the_end(&st)),
            _ => std::process::exit(0),
        }
    }
}

const WAKE: u64 = 1;

pub(super) fn quit_message() -> [u8; 24] {
    let mut m = [0u8; 24];
    m[..8].copy_from_slice(&2u64.to_le_bytes());
    m
}

/// The first process, once it handed over: waits for the live process's exit status (and
/// notices a live process that died without one).
pub(super) fn wait_for_the_end(st: &Shared) -> i32 {
    let mut live: Option<Pid> = None;
    let mut status = File::from(st.status_r.try_clone().unwrap_or_else(|_| std::process::exit(71)));
    let mut live_r = File::from(st.live_r.try_clone().unwrap_or_else(|_| std::process::exit(71)));
    loop {
        let (status_ready, live_ready) = {
            let mut fds =
                [PollFd::new(status.as_fd(), PollFlags::POLLIN), PollFd::new(live_r.as_fd(), PollFlags::POLLIN)];
            match poll(&mut fds, PollTimeout::from(200u16)) {
                Ok(_) => {
                    (fds[0].revents().is_some_and(|e| !e.is_empty()), fds[1].revents().is_some_and(|e| !e.is_empty()))
                }
                Err(_) => (false, false),
            }
        };
        if live_ready {
            let mut pid = [0u8; 4];
            if live_r.read_exact(&mut pid).is_ok() {
                live = Some(Pid::from_raw(i32::from_le_bytes(pid)));
            }
            continue;
        }
        if status_ready {
            let mut b = [0u8; 1];
            return if status.read_exact(&mut b).is_ok() { b[0] as i32 } else { 1 };
        }
        if let Some(pid) = live
            && nix::sys::signal::kill(pid, None).is_err()
        {
            // Its status may have arrived just before it ended.
            let mut b = [0u8; 1];
            let mut fds = [PollFd::new(status.as_fd(), PollFlags::POLLIN)];
            if poll(&mut fds, PollTimeout::ZERO).is_ok_and(|n| n > 0) && status.read_exact(&mut b).is_ok() {
                return b[0] as i32;
            }
            eprintln!("ccl sim: --inspect: the inspecting process ended unexpectedly");
            return 1;
        }
    }
}

/// Standard input read one byte at a time, so that a copy of this process made by `:back`
/// goes on at exactly the next line (a buffer would hold lines it never sees).
#[derive(Default)]
pub(super) struct Unbuffered {
    byte: [u8; 1],
    have: bool,
}

impl Read for Unbuffered {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if buf.is_empty() {
            return Ok(0);
        }
        let n = std::io::BufRead::fill_buf(self)?.len().min(1);
        if n == 1 {
            buf[0] = self.byte[0];
            self.have = false;
        }
        Ok(n)
    }
}

impl std::io::BufRead for Unbuffered {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        if !self.have {
            loop {
                match nix::unistd::read(std::io::stdin().as_fd(), &mut self.byte) {
                    Ok(0) => return Ok(&[]),
                    Ok(_) => break,
                    Err(nix::errno::Errno::EINTR) => continue,
                    Err(e) => return Err(std::io::Error::from(e)),
                }
            }
            self.have = true;
        }
        Ok(&self.byte)
    }

    fn consume(&mut self, amt: usize) {
        if amt > 0 {
            self.have = false;
        }
    }
}
