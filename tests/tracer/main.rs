//! The tracer through the public API, in one test binary, by what it exercises:
//! `closed_form` (radiance against closed forms), `path` (the path integrator's identities),
//! `path_mitsuba` (against Mitsuba 3), `flip` (LDR-FLIP against NVIDIA's implementation),
//! `shading_modes`, `determinism`, `golden` (the shipped scenes' golden images), and
//! rendering headless: `adaptive` (adaptive sampling), `area_lights`, `depth_of_field`,
//! `skips` (what a scene does not need is skipped, the image unchanged), `views` (the
//! diagnostic views), `reshade` (re-shading from cached hits is the fresh render) and
//! `worker_protocol` (the viewer's render worker, without a window; its memory soak keeps a
//! binary of its own, `tests/worker_soak.rs`, so that the process's resident memory is its
//! alone). Run one part with a filter, e.g. `cargo test --test tracer reshade::`.

#[path = "../support/mod.rs"]
mod support;

mod adaptive;
mod area_lights;
mod closed_form;
mod depth_of_field;
mod determinism;
mod flip;
mod golden;
mod path;
mod path_mitsuba;
mod reshade;
mod shading_modes;
mod skips;
mod views;
mod worker_protocol;
