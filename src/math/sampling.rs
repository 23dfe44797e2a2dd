//! Deterministic sample sequences: each sample's numbers depend only on (seed, pixel, sample
//! index, dimension), never on threads or timing.
//!
//! Anti-aliasing positions use the R2 low-discrepancy sequence (Roberts 2018), Cranley-Patterson
//! rotated per pixel by a hash of (seed, pixel); the first N samples of a pixel are well spread
//! for every N, which is what progressive refinement needs.

/// A 64-bit mix (SplitMix64's finaliser): consecutive inputs give unrelated outputs.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Hash of a seed and up to four integers.
#[inline]
pub fn hash4(seed: u64, a: u32, b: u32, c: u32, d: u32) -> u64 {
    let mut h = mix64(seed ^ 0x9e37_79b9_7f4a_7c15);
    h = mix64(h ^ (a as u64) ^ ((b as u64) << 32));
    mix64(h ^ (c as u64) ^ ((d as u64) << 32))
}

/// Maps the top 24 bits of `h` to [0, 1).
#[inline]
pub fn unit_f32(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

// The R2 sequence's generators: 1/g and 1/g^2 with g the plastic number, as 0.64 fixed point so
// the sequence is exact integer arithmetic (no drift for large sample indices).
const R2_A1: u64 = 0xC13F_A9A9_02A6_328F;
const R2_A2: u64 = 0x91E1_0DA5_C79E_7B1D;

/// Per-pixel sample positions in [0,1)^2, plus further per-sample random dimensions.
#[derive(Clone, Copy, Debug)]
pub struct PixelSampler {
    seed: u64,
    px: u32,
    py: u32,
    rotation: (u64, u64),
}

impl PixelSampler {
    pub fn new(seed: u64, px: u32, py: u32) -> Self {
        let h = hash4(seed, px, py, 0x5a3c, 0);
        Self {
            seed,
            px,
            py,
            rotation: (h, mix64(h)),
        }
    }

    /// The position inside the pixel of sample `index`, each coordinate in [0, 1).
    #[inline]
    pub fn pixel_offset(&self, index: u32) -> (f32, f32) {
        let i = index as u64;
        let x = self.rotation.0.wrapping_add(i.wrapping_mul(R2_A1));
        let y = self.rotation.1.wrapping_add(i.wrapping_mul(R2_A2));
        (unit_f32(x), unit_f32(y))
    }

    /// A further 2D point for sample `index` in dimension pair `dim` (lens, area lights, ...),
    /// an R2 point rotated independently per dimension so dimensions do not correlate.
    #[inline]
    pub fn dimension_2d(&self, index: u32, dim: u32) -> (f32, f32) {
        let h = hash4(self.seed, self.px, self.py, 0x77e1, dim);
        let i = index as u64;
        let x = h.wrapping_add(i.wrapping_mul(R2_A1));
        let y = mix64(h).wrapping_add(i.wrapping_mul(R2_A2));
        (unit_f32(x), unit_f32(y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_are_in_unit_square_and_well_spread() {
        let s = PixelSampler::new(7, 3, 4);
        let n = 64;
        let mut grid = [0u32; 16];
        for i in 0..n {
            let (x, y) = s.pixel_offset(i);
            assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
            grid[(x * 4.0) as usize * 4 + (y * 4.0) as usize] += 1;
        }
        // Low discrepancy: 64 points fill every cell of a 4x4 grid, each close to 4.
        assert!(grid.iter().all(|&c| (2..=6).contains(&c)), "{grid:?}");
    }

    #[test]
    fn same_inputs_same_numbers() {
        let a = PixelSampler::new(1, 10, 20).pixel_offset(5);
        let b = PixelSampler::new(1, 10, 20).pixel_offset(5);
        assert_eq!(a, b);
        assert_ne!(a, PixelSampler::new(2, 10, 20).pixel_offset(5));
    }
}
