//! The tracer: camera rays, shading, the Whitted recursion, the film, the progressive pass
//! schedule, and the background worker that runs it. Knows nothing of the GUI: the worker
//! wakes its client through a callback.

pub mod bsdf;
pub mod film;
pub mod inspect;
pub mod integrator;
pub mod path;
pub mod radiance;
pub mod render;
pub mod reshade;
pub mod schedule;
pub mod shading;
pub mod stats;
pub mod tiles;
pub mod views;
pub mod worker;

/// The reflection and refraction laws and Fresnel, which live with the other numeric building
/// blocks (`math::optics`) because materials precompute with them too.
pub use crate::math::optics;

pub use film::Film;
pub use integrator::{Skips, Tracer};
pub use render::{RenderOptions, render_image};
pub use schedule::Pass;
pub use stats::RayCounters;
