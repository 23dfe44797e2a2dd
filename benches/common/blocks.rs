//! Rays of an image reordered by pixel blocks, for the benches that trace camera rays in
//! packets (`embree`, `image_cost`).

use glint::math::Ray;

/// Pixels on a side of a block: one 8x8 block is one packet.
pub const BLOCK: usize = 8;

/// `rays` (row-major over a `width` x `height` image, both multiples of [`BLOCK`]) reordered
/// block by block, each block's rays row-major within it.
pub fn in_blocks(rays: &[Ray], width: usize, height: usize) -> Vec<Ray> {
    assert!(width.is_multiple_of(BLOCK) && height.is_multiple_of(BLOCK) && rays.len() == width * height);
    let mut out = Vec::with_capacity(rays.len());
    for by in (0..height).step_by(BLOCK) {
        for bx in (0..width).step_by(BLOCK) {
            for y in by..by + BLOCK {
                out.extend_from_slice(&rays[y * width + bx..y * width + bx + BLOCK]);
            }
        }
    }
    out
}
