//! The three preconditions of the seed, checked before any tile starts.

use crate::geometry::{ElemKind, covering_tiles};
use crate::grs::Grs;
use crate::map::TestbedMap;
use ccl_lang::diagnostic::Diagnostic;
use ccl_lang::source::Span;

/// Checks the testbed and the structure; the first violation is returned as a diagnostic
/// (`header` is the span of the structure's `testbed` line, `map_span` of the testbed map).
pub fn check(map: &TestbedMap, grs: &Grs, header: Span, map_span: Option<Span>) -> Result<(), Diagnostic> {
    // 1. The testbed is complete.
    if let Err(m) = map.check_complete() {
        let d = match map_span {
            Some(s) => Diagnostic::error(s, format!("precondition 1 fails: {m}")),
            None => Diagnostic::bare(format!("precondition 1 fails: {m}")),
        };
        return Err(d.with_hint("each column must be one contiguous run of tiles ending at the front row"));
    }
    // A structure drawn for a smaller testbed stands at the back-left of a bigger one (its
    // coordinates are the same there); the checks below run on the real testbed.
    if grs.rows > map.rows || grs.cols > map.cols {
        return Err(Diagnostic::error(
            header,
            format!(
                "the structure is drawn for a {}x{} testbed, bigger than the {}x{} testbed",
                grs.rows, grs.cols, map.rows, map.cols
            ),
        )
        .with_hint("use --testbed with at least the structure's size, or redraw the structure"));
    }
    // 2. Physically attainable: trusses end at nodes; everything is over an existing tile.
    for (f, floor) in grs.floors.iter().enumerate() {
        for e in floor {
            let at = grs.origin(f, *e).unwrap_or(header);
            if covering_tiles(*e, map).is_empty() {
                return Err(Diagnostic::error(
                    at,
                    format!("precondition 2 fails: {} on floor {} is not over any tile of the testbed", e, f + 1),
                )
                .with_hint("the structure does not fit the testbed map"));
            }
            if let Some(ends) = e.ends() {
                for n in ends {
                    if !floor.contains(&n) {
                        let what = if e.kind == ElemKind::HTruss { "horizontal" } else { "vertical" };
                        return Err(Diagnostic::error(at, format!("precondition 2 fails: the {what} truss {} on floor {} does not end at a node at ({},{})", e, f + 1, n.x, n.y))
                            .with_hint("every truss must end at a node at both ends"));
                    }
                }
            }
        }
    }
    // 3. Resources enter through the front face only: every column with work has a front tile
    // (its feeder) in the front row.
    for c in 0..map.cols as i32 {
        if let Some(front) = map.front_of_column(c)
            && front != map.rows as i32 - 1
        {
            return Err(Diagnostic::bare(format!(
                "precondition 3 fails: column {c} has no tile on the entry face (row {})",
                map.rows - 1
            )));
        }
    }
    Ok(())
}
