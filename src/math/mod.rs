//! Small numeric building blocks shared by the tracer: rays, robust ray offsets, and
//! deterministic sample sequences, warps and discrete distributions.

pub mod float;
pub mod microfacet;
pub mod optics;
pub mod ray;
pub mod sampling;
pub mod warp;

pub use ray::Ray;
