//! The numerical-stability suite. Each test prints its figures and merges them into
//! `target/stress/report.json`; `docs/accuracy.md` shows the current table. Heavy variants are
//! `#[ignore]`d; CI runs them with `cargo test --test robustness stress:: -- --include-ignored`.

mod acne_scale;
mod analytic;
mod census;
mod common;
mod degenerate;
mod determinism;
mod far_origin;
mod refraction;
mod smooth_shading;
mod sphere_precision;
mod thin_gaps;
mod watertight;
