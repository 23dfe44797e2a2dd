//! Rendering, headless, in one test binary, by what it exercises: `adaptive` (adaptive
//! sampling), `area_lights`, `depth_of_field`, `skips` (what a scene does not need is skipped,
//! the image unchanged), `views` (the diagnostic views), `reshade` (re-shading from cached
//! hits is the fresh render) and `worker_protocol` (the viewer's render worker, without a
//! window; its memory soak keeps a binary of its own, `tests/worker_soak.rs`, so that the
//! process's resident memory is its alone). Run one part with a filter, e.g. `cargo test --test render reshade::`.

#[path = "../common/worker_events.rs"]
mod worker_events;

mod adaptive;
mod area_lights;
mod depth_of_field;
mod reshade;
mod skips;
mod views;
mod worker_protocol;
