//! Ray/primitive intersection and the bounding volume hierarchy. Everything here is
//! infallible on the hot path: inputs were validated when the scene was built.

pub mod aabb;
pub mod bvh;
pub mod sphere;
pub mod triangle;

pub use aabb::Aabb;
pub use bvh::{Bvh, BvhNode};
