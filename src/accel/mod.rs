//! Ray/primitive intersection and the bounding volume hierarchy. Everything here is
//! infallible on the hot path: inputs were validated when the scene was built.

pub mod aabb;
pub mod bvh;
pub mod packet;
pub mod sphere;
pub mod triangle;

pub use aabb::Aabb;
pub use bvh::{Bvh, BvhNode};

use glam::Vec3;
use rayon::prelude::*;

/// Work items per rayon task in a build's per-triangle and per-leaf loops: smaller meshes
/// (most of a scene's objects) are done in one task.
pub(crate) const BUILD_CHUNK: usize = 4096;

/// Each triangle's bounding box, in parallel, in order.
pub fn triangle_bounds(tris: &[[Vec3; 3]]) -> Vec<Aabb> {
    tris.par_iter()
        .with_min_len(BUILD_CHUNK)
        .map(|t| Aabb::from_point(t[0]).grow(t[1]).grow(t[2]))
        .collect()
}

/// The indices of `mask`'s set bits, lowest first: the lanes a vector pass left to the
/// scalar code.
#[inline(always)]
pub fn set_bits(mut mask: u32) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (mask != 0).then(|| {
            let i = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            i
        })
    })
}

/// A xorshift stream of numbers in [0, 1) (24-bit steps), for the randomised tests of the
/// intersection kernels.
#[cfg(test)]
pub(crate) fn unit_stream(mut h: u64) -> impl FnMut() -> f32 {
    move || {
        h ^= h << 13;
        h ^= h >> 7;
        h ^= h << 17;
        (h >> 40) as f32 / (1u64 << 24) as f32
    }
}
