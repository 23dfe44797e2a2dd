//! Robustness, in one test binary: `stress` (numerical stability: acne, watertightness, thin
//! gaps, far-away scenes, degenerate input), `hostile` (the hostile-input corpus through the
//! library and the binary) and the property fuzzers `fuzz_scene`, `fuzz_obj` and `fuzz_gltf`.
//! Run one part with a filter: `cargo test --test robustness stress::`; the long runs CI makes:
//! `GLINT_HOSTILE_MUTANTS=2000 cargo test --test robustness hostile:: -- --nocapture`,
//! `GLINT_FUZZ_CASES=20000 cargo test --test robustness fuzz_ -- --nocapture`.

#[path = "../support/mod.rs"]
mod support;

mod fuzz_gltf;
mod fuzz_obj;
mod fuzz_scene;
mod hostile;
mod stress;
