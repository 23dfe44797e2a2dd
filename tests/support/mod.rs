//! What the test binaries share, in one place: scenes from TOML text, renders and scratch
//! folders (`scenes`, re-exported here), the render worker's event helpers
//! (`worker_events`), the viewer's kittest harness (`viewer_harness`), the fuzz tests'
//! proptest runner (`fuzz_runner`) and raw byte mutations (`mutate`). Each binary includes it
//! with `#[path = "../support/mod.rs"] mod support;` and uses the part it needs.
#![allow(dead_code, unused_imports)]

pub mod fuzz_runner;
pub mod mutate;
pub mod scenes;
#[cfg(feature = "gui")]
pub mod viewer_harness;
pub mod worker_events;

pub use scenes::*;
