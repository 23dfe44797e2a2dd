//! Small numeric building blocks shared by every layer: rays, robust ray offsets, colour,
//! deterministic sample sequences, warps and discrete distributions, optics and microfacets.

pub mod color;
pub mod float;
pub mod microfacet;
pub mod optics;
pub mod ray;
pub mod sampling;
pub mod warp;

pub use ray::Ray;
