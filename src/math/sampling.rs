//! Deterministic sample sequences: each sample's numbers depend only on (seed, pixel, sample
//! index, dimension), never on threads or timing.
//!
//! Every 2D dimension pair (the position inside the pixel, the lens, each area light at each
//! depth) is an Owen-scrambled Sobol' (0,2)-sequence with its own scramble and its own
//! shuffled sample order (Burley 2020, "Practical Hash-based Owen Scrambling", with the
//! Laine-Karras permutation). The first N samples of a pixel are stratified for every N that
//! is a power of two, in every pair, and pairs are decorrelated from one another: reusing one
//! lattice with different offsets (Cranley-Patterson rotation) would tie a light's sample
//! points to the pixel jitter and bias soft shadows.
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
    hash4_finish(hash4_prefix(seed, a, b), c, d)
}

/// The part of [`hash4`] that reads only `seed, a, b`: a pixel's samples share it.
#[inline]
fn hash4_prefix(seed: u64, a: u32, b: u32) -> u64 {
    mix64(mix64(seed ^ 0x9e37_79b9_7f4a_7c15) ^ (a as u64) ^ ((b as u64) << 32))
}

/// [`hash4`] from its prefix.
#[inline]
fn hash4_finish(prefix: u64, c: u32, d: u32) -> u64 {
    mix64(prefix ^ (c as u64) ^ ((d as u64) << 32))
}

/// Maps the top 24 bits of `h` to [0, 1).
#[inline]
pub fn unit_f32(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// The Laine-Karras hash permutation: a bijection on u32 that only lets each bit depend on
/// the bits below it, which is what nested uniform (Owen) scrambling needs.
#[inline]
fn laine_karras(mut x: u32, seed: u32) -> u32 {
    x = x.wrapping_add(seed);
    x ^= x.wrapping_mul(0x6c50_b47c);
    x ^= x.wrapping_mul(0xb82f_1e52);
    x ^= x.wrapping_mul(0xc7af_e638);
    x ^= x.wrapping_mul(0x8d22_f6e6);
    x
}

/// Nested uniform scramble of a 32-bit fixed-point value (bits reversed so the hash's
/// low-to-high dependence becomes high-to-low).
#[cfg(test)]
fn owen_scramble(x: u32, seed: u32) -> u32 {
    laine_karras(x.reverse_bits(), seed).reverse_bits()
}

/// The second Sobol' dimension's generator matrix applied to each possible byte of the index,
/// one table per byte position: `SOBOL_Y[k][b]` is the XOR of the direction numbers of the set
/// bits of `b << 8k` (direction numbers `v_0 = 1 << 31`, `v_{n+1} = v_n ^ (v_n >> 1)`).
/// Four lookups replace a loop over up to 32 bits: the shuffled index of sample 0 is a random
/// 32-bit value, and that loop was 9% of a 1-spp render's instructions.
const SOBOL_Y: [[u32; 256]; 4] = sobol_y_tables();

const fn sobol_y_tables() -> [[u32; 256]; 4] {
    let mut v = [0u32; 32];
    v[0] = 1 << 31;
    let mut n = 1;
    while n < 32 {
        v[n] = v[n - 1] ^ (v[n - 1] >> 1);
        n += 1;
    }
    let mut t = [[0u32; 256]; 4];
    let mut k = 0;
    while k < 4 {
        let mut b = 1;
        while b < 256 {
            // The lowest set bit's direction number, XORed onto the byte without it.
            let low = (b as u32).trailing_zeros() as usize;
            t[k][b] = t[k][b & (b - 1)] ^ v[8 * k + low];
            b += 1;
        }
        k += 1;
    }
    t
}

/// [`SOBOL_Y`] with every entry bit-reversed.
const SOBOL_Y_REVERSED: [[u32; 256]; 4] = {
    let mut t = SOBOL_Y;
    let mut k = 0;
    while k < 4 {
        let mut b = 0;
        while b < 256 {
            t[k][b] = t[k][b].reverse_bits();
            b += 1;
        }
        k += 1;
    }
    t
};

/// The first two Sobol' dimensions of index `i`, as 0.32 fixed point.
#[cfg(test)]
fn sobol_2d(i: u32) -> (u32, u32) {
    let byte = |k: usize| SOBOL_Y[k][((i >> (8 * k)) & 0xff) as usize];
    (i.reverse_bits(), byte(0) ^ byte(1) ^ byte(2) ^ byte(3))
}

/// The second Sobol' dimension of index `i`, bit-reversed.
#[inline]
fn sobol_y_reversed(i: u32) -> u32 {
    let byte = |k: usize| SOBOL_Y_REVERSED[k][((i >> (8 * k)) & 0xff) as usize];
    byte(0) ^ byte(1) ^ byte(2) ^ byte(3)
}

/// Maps a 0.32 fixed-point value to [0, 1) (what [`reversed_units`] does in a vector).
#[cfg(test)]
fn to_unit(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// Per-pixel sample points: 2D points in [0,1)^2 per (sample index, dimension pair).
#[derive(Clone, Copy, Debug)]
pub struct PixelSampler {
    /// `hash4(seed, px, py, ..)`'s first two rounds, computed once per pixel: every
    /// dimension's hash then costs one round instead of three (same values).
    pixel_hash: u64,
}

impl PixelSampler {
    pub fn new(seed: u64, px: u32, py: u32) -> Self {
        Self {
            pixel_hash: hash4_prefix(seed, px, py),
        }
    }

    /// Sample `index` of the pixel, whose points every dimension pair reads.
    #[inline]
    pub fn sample(&self, index: u32) -> PixelSample {
        PixelSample {
            pixel_hash: self.pixel_hash,
            index_reversed: index.reverse_bits(),
        }
    }

    /// The position inside the pixel of sample `index`, each coordinate in [0, 1).
    #[inline]
    pub fn pixel_offset(&self, index: u32) -> (f32, f32) {
        self.sample(index).pixel_offset()
    }

    /// The 2D point of sample `index` in dimension pair `dim` (0: pixel position, then lens,
    /// area lights, ...).
    #[inline]
    pub fn dimension_2d(&self, index: u32, dim: u32) -> (f32, f32) {
        self.sample(index).dimension_2d(dim)
    }
}

/// One sample of a pixel: its points in every dimension pair. A path asks for several
/// pairs of the same sample, so the index's bit reversal (the first step of its Owen
/// scramble) is done once here.
#[derive(Clone, Copy, Debug)]
pub struct PixelSample {
    pixel_hash: u64,
    index_reversed: u32,
}

impl Default for PixelSample {
    /// Sample 0 of pixel (0, 0) under seed 0.
    fn default() -> Self {
        PixelSampler::new(0, 0, 0).sample(0)
    }
}

impl PixelSample {
    /// The position inside the pixel, each coordinate in [0, 1).
    #[inline]
    pub fn pixel_offset(&self) -> (f32, f32) {
        self.dimension_2d(0)
    }

    /// The 2D point in dimension pair `dim` (0: pixel position, then lens, area lights, ...).
    #[inline]
    pub fn dimension_2d(&self, dim: u32) -> (f32, f32) {
        let h = hash4_finish(self.pixel_hash, 0x5a3c, dim);
        // `owen_scramble(index, h as u32)`, its first reversal done once per sample.
        let shuffled = laine_karras(self.index_reversed, h as u32).reverse_bits();
        let sx = (h >> 32) as u32;
        let sy = mix64(h) as u32;
        // `owen_scramble(x, sx)` and `owen_scramble(y, sy)` for `(x, y) = sobol_2d(shuffled)`,
        // without the reversals that cancel: x is `shuffled` reversed, and y is taken
        // reversed from the tables (bit reversal distributes over XOR).
        let (x, y_reversed) = (shuffled, sobol_y_reversed(shuffled));
        reversed_units(laine_karras(x, sx), laine_karras(y_reversed, sy))
    }
}

/// `(to_unit(a.reverse_bits()), to_unit(b.reverse_bits()))`, both at once in one vector: a
/// byte shuffle reverses the bits of every byte (a nibble table each way), another the bytes
/// of each word. A scalar reversal is 17 instructions a value on x86-64 without GFNI, and
/// these two were a fifth of the sampler's instructions.
#[inline]
fn reversed_units(a: u32, b: u32) -> (f32, f32) {
    use wide::{f32x4, i32x4, u8x16, u32x4};
    // The nibble n reversed, placed in the high half of a byte, and in the low half.
    const REVERSED_TO_HIGH: u8x16 = u8x16::from_array([
        0x00, 0x80, 0x40, 0xc0, 0x20, 0xa0, 0x60, 0xe0, 0x10, 0x90, 0x50, 0xd0, 0x30, 0xb0, 0x70, 0xf0,
    ]);
    const REVERSED_TO_LOW: u8x16 = u8x16::from_array([
        0x0, 0x8, 0x4, 0xc, 0x2, 0xa, 0x6, 0xe, 0x1, 0x9, 0x5, 0xd, 0x3, 0xb, 0x7, 0xf,
    ]);
    const BYTES_OF_EACH_WORD_REVERSED: u8x16 =
        u8x16::from_array([3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12]);
    let words = u32x4::from_array([a, b, 0, 0]);
    let low: u8x16 = wide::bytemuck::cast(words & u32x4::splat(0x0f0f_0f0f));
    let high: u8x16 = wide::bytemuck::cast(words.unbounded_shr_scalar(4) & u32x4::splat(0x0f0f_0f0f));
    let bytes_reversed = REVERSED_TO_HIGH.shuffle(low) | REVERSED_TO_LOW.shuffle(high);
    let reversed: u32x4 = wide::bytemuck::cast(bytes_reversed.shuffle(BYTES_OF_EACH_WORD_REVERSED));
    // `to_unit`: the top 24 bits, exact in an f32 (so signed conversion is the same).
    let top: i32x4 = wide::bytemuck::cast(reversed.unbounded_shr_scalar(8));
    let units = top.round_float() * f32x4::splat(1.0 / (1u32 << 24) as f32);
    let [x, y, _, _] = units.to_array();
    (x, y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sample points are the composition the module docs describe: the index Owen-
    /// scrambled (shuffled), its Sobol' point, each coordinate Owen-scrambled.
    #[test]
    fn points_are_scrambled_sobol_points() {
        for (seed, px, py) in [(0u64, 0u32, 0u32), (7, 3, 4), (u64::MAX, 1279, 719)] {
            let s = PixelSampler::new(seed, px, py);
            for dim in [0, 1, 5] {
                let h = hash4(seed, px, py, 0x5a3c, dim);
                for index in (0..300).chain([1 << 20, u32::MAX]) {
                    let (x, y) = sobol_2d(owen_scramble(index, h as u32));
                    let expected = (
                        to_unit(owen_scramble(x, (h >> 32) as u32)),
                        to_unit(owen_scramble(y, mix64(h) as u32)),
                    );
                    let got = s.dimension_2d(index, dim);
                    assert_eq!(
                        (got.0.to_bits(), got.1.to_bits()),
                        (expected.0.to_bits(), expected.1.to_bits())
                    );
                }
            }
        }
    }

    /// The vector reversal is the scalar one, on edge values and a hashed stream.
    #[test]
    fn reversed_units_match_the_scalar_reversal() {
        let mut h = 0x0123_4567_89ab_cdefu64;
        let hashed = (0..100_000).map(|_| {
            h = mix64(h);
            ((h >> 32) as u32, h as u32)
        });
        let edges = [(0, u32::MAX), (1, 1 << 31), (0xff, 0xff00), (0x8000_0001, 0x7fff_fffe)];
        for (a, b) in edges.into_iter().chain(hashed) {
            let (x, y) = reversed_units(a, b);
            let (ex, ey) = (to_unit(a.reverse_bits()), to_unit(b.reverse_bits()));
            assert_eq!(
                (x.to_bits(), y.to_bits()),
                (ex.to_bits(), ey.to_bits()),
                "{a:#x} {b:#x}"
            );
        }
    }

    /// The table form of the second dimension is the generator-matrix product bit by bit.
    #[test]
    fn sobol_tables_match_the_bit_by_bit_product() {
        let by_bits = |i: u32| {
            let (mut y, mut v, mut bits) = (0u32, 1u32 << 31, i);
            while bits != 0 {
                if bits & 1 != 0 {
                    y ^= v;
                }
                bits >>= 1;
                v ^= v >> 1;
            }
            y
        };
        let mut h = 0x1234_5678_9abc_def0u64;
        let probes = (0..4096u32).chain((0..4096).map(|_| {
            h = mix64(h);
            h as u32
        }));
        for i in probes.chain([u32::MAX, 1 << 31, 0x8000_0001]) {
            assert_eq!(sobol_2d(i), (i.reverse_bits(), by_bits(i)), "index {i:#x}");
            assert_eq!(sobol_y_reversed(i), by_bits(i).reverse_bits(), "index {i:#x}");
        }
    }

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
    fn every_power_of_two_prefix_is_stratified_in_every_pair() {
        let s = PixelSampler::new(3, 17, 5);
        for dim in 0..4 {
            for n in [4u32, 16, 64] {
                let k = (n as f32).sqrt() as usize;
                let mut grid = vec![0u32; k * k];
                for i in 0..n {
                    let (x, y) = s.dimension_2d(i, dim);
                    grid[(x * k as f32) as usize * k + (y * k as f32) as usize] += 1;
                }
                assert!(grid.iter().all(|&c| c == 1), "dim {dim}, n {n}: {grid:?}");
            }
        }
    }

    #[test]
    fn pairs_are_decorrelated() {
        // The lens pair must not be a shifted copy of the pixel pair.
        let s = PixelSampler::new(0, 2, 2);
        let n = 1024;
        let (mut sxy, mut sx, mut sy) = (0.0f64, 0.0f64, 0.0f64);
        for i in 0..n {
            let a = s.dimension_2d(i, 0).1 as f64;
            let b = s.dimension_2d(i, 1).1 as f64;
            sxy += a * b;
            sx += a;
            sy += b;
        }
        let cov = sxy / n as f64 - (sx / n as f64) * (sy / n as f64);
        assert!(cov.abs() < 0.01, "covariance {cov}");
    }

    #[test]
    fn same_inputs_same_numbers() {
        let a = PixelSampler::new(1, 10, 20).pixel_offset(5);
        let b = PixelSampler::new(1, 10, 20).pixel_offset(5);
        assert_eq!(a, b);
        assert_ne!(a, PixelSampler::new(2, 10, 20).pixel_offset(5));
    }
}
