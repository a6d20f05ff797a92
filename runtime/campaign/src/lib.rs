//! Fault campaigns (`ccl campaign`): the tool a researcher characterises the tile algorithm
//! with. `gen` writes RUNS files (one `ccl sim` run per line) for the standard sweeps, `run`
//! executes one in parallel (or one shard of it, for a cluster), `merge` joins shards, and
//! every results directory holds `results.jsonl`, `summary.json` and a self-contained
//! `report.html`. See docs/campaigns.md.

pub mod cli;
pub mod exec;
pub mod html;
pub mod markdown;
pub mod results;
pub mod runs;
pub mod sweep;
