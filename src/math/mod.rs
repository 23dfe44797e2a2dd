//! Small numeric building blocks shared by the tracer: rays, robust ray offsets, and
//! deterministic sample sequences.

pub mod float;
pub mod ray;
pub mod sampling;

pub use ray::Ray;
