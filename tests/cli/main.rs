//! The command line and files, in one test binary: `commands` (`glint render` on bad command
//! lines and weird scenes), `compare` (`glint compare` and image metrics), `ray_tree`
//! (`glint inspect` and the ray-tree inspector against truth) and `atomic_write` (saves and
//! exports never leave a half-written file). Run one part with a filter, e.g.
//! `cargo test --test cli compare::`.

#[path = "../support/mod.rs"]
mod support;

mod atomic_write;
mod commands;
mod compare;
mod ray_tree;
