//! Run-time traps: why evaluation stopped early (an error, the budget, an interrupt), with the
//! call chain that led there, and how each becomes a diagnostic.

use ccl_lang::Span;
use ccl_lang::diagnostic::Diagnostic;

/// Why evaluation stopped early.
pub enum TrapKind {
    /// A run-time error.
    Error {
        /// What went wrong.
        message: String,
        /// Where.
        span: Span,
        /// What to do about it.
        hint: Option<String>,
        /// Call sites of the lambdas the error happened in, innermost first.
        calls: Vec<Span>,
        /// The step or memory budget ran out (the guarded command it ran out in is named).
        budget: bool,
        /// The guarded command that was running, for a budget error.
        guard: Option<Span>,
    },
    /// `exit()` was called.
    Exit,
    /// The run was interrupted (Ctrl-C).
    Interrupt,
}

/// A trap, boxed so that `Result<Value, Trap>` stays small on the hot path.
pub struct Trap(pub Box<TrapKind>);

impl Trap {
    /// A run-time error at `span`.
    #[cold]
    pub fn error(span: Span, message: impl Into<String>) -> Trap {
        Trap(Box::new(TrapKind::Error {
            message: message.into(),
            span,
            hint: None,
            calls: Vec::new(),
            budget: false,
            guard: None,
        }))
    }

    /// A run-time error with a hint.
    #[cold]
    pub fn error_hint(span: Span, message: impl Into<String>, hint: impl Into<String>) -> Trap {
        Trap(Box::new(TrapKind::Error {
            message: message.into(),
            span,
            hint: Some(hint.into()),
            calls: Vec::new(),
            budget: false,
            guard: None,
        }))
    }

    /// The step or memory budget ran out at `span`.
    #[cold]
    pub fn budget(span: Span, message: impl Into<String>, hint: impl Into<String>) -> Trap {
        Trap(Box::new(TrapKind::Error {
            message: message.into(),
            span,
            hint: Some(hint.into()),
            calls: Vec::new(),
            budget: true,
            guard: None,
        }))
    }

    /// True for a budget error ([`Trap::budget`]).
    pub fn is_budget(&self) -> bool {
        matches!(&*self.0, TrapKind::Error { budget: true, .. })
    }

    /// Names the guarded command a budget error happened in (other traps are unchanged).
    #[cold]
    pub fn in_guard(mut self, span: Span) -> Trap {
        if let TrapKind::Error { budget: true, guard, .. } = &mut *self.0 {
            *guard = Some(span);
        }
        self
    }

    /// Notes that the error passed through the call at `span`.
    #[cold]
    pub fn called_from(mut self, span: Span) -> Trap {
        if let TrapKind::Error { calls, .. } = &mut *self.0
            && calls.len() < 8
        {
            calls.push(span);
        }
        self
    }

    /// The diagnostic for an error trap (`None` for exit and interrupt).
    pub fn to_diagnostic(&self) -> Option<Diagnostic> {
        match &*self.0 {
            TrapKind::Error { message, span, hint, calls, guard, .. } => {
                let mut d = Diagnostic::error(*span, message.clone()).at_run_time();
                for (i, c) in calls.iter().enumerate() {
                    let what = if i == 0 { "in the lambda called here" } else { "called from here" };
                    d = d.with_label(*c, what);
                }
                if let Some(g) = guard {
                    d = d.with_label(*g, "in this guarded command");
                }
                if let Some(h) = hint {
                    d = d.with_hint(h.clone());
                }
                Some(d)
            }
            _ => None,
        }
    }
}

/// Results of evaluation.
pub type R<T> = Result<T, Trap>;
