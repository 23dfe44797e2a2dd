//! Glint: a CPU ray tracer (Whitted and path tracing) with an interactive, progressively
//! refining viewer.
//!
//! The crate is layered, one folder per layer:
//! - [`scene_desc`]: the TOML scene format exactly as users write it (`SceneDesc`), with
//!   errors that name the file, line and field path;
//! - [`scene`]: the immutable, render-ready snapshot built (and validated) from a description:
//!   resolved materials, world-space geometry, lights and camera;
//! - [`accel`]: ray/primitive intersection and the BVH;
//! - [`tracer`]: camera rays, shading, the recursion, the film, progressive scheduling and
//!   the render worker;
//! - [`cli`]: the headless `glint render` command;
//! - [`compare`]: image metrics (RMSE, relMSE, PSNR, LDR-FLIP) and difference heat maps;
//! - [`math`] and [`atomic_file`], at the bottom: numeric building blocks and colour, and
//!   saving files so that a crash never leaves half of one;
//! - `viewer` (feature `gui`): the egui/eframe front end. Nothing else names egui or wgpu.
//!
//! # Conventions
//! - Right-handed coordinates, y up; the camera looks from `position` toward `look_at`.
//!   Pixel (0, 0) is the top-left corner; `right = normalize(forward x up)`.
//! - Radiometry is physically based and linear RGB inside the tracer. The Lambert BRDF is
//!   `albedo / pi`; a point light has radiant intensity `I` (W/sr) with 1/r^2 falloff, a
//!   directional light has irradiance `E` (W/m^2) at normal incidence. sRGB encoding happens
//!   only when an image is shown or written as 8-bit.
//! - Surfaces are two-sided for shading; "entering" vs "exiting" a dielectric is decided by
//!   the geometric normal (`ng`, outward by the triangle winding or the sphere's outside).
//! - Directions in shading code follow pbrt-v4: `wo` and `wi` point away from the surface,
//!   `n` is the shading normal, `ng` the geometric one.
//! - Every sample's random numbers are a function of (seed, pixel, sample index) only, so an
//!   image's bits do not depend on the thread count or the order in which tiles run.

pub mod accel;
pub mod atomic_file;
pub mod cli;
pub mod compare;
pub mod image_io;
pub mod math;
pub mod scene;
pub mod scene_desc;
pub mod tracer;
#[cfg(feature = "gui")]
pub mod viewer;
