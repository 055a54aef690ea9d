//! The committed weights and the `itx` binary end to end: the command line, `itx eval`, the
//! committed results, pictures and the bag replay.

#[path = "../support/mod.rs"]
mod support;

mod cli;
mod committed_results;
mod docs;
mod eval_cli;
mod launch;
mod render;
mod replay;
