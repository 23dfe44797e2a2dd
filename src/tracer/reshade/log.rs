//! The per-pixel ray log: one op per ray a sample's tree asked for, and the 62-bit keys that
//! tell whether a ray is the one logged.

use crate::math::Ray;
use crate::scene::{Hit, PrimRef};

/// One logged ray: its key and what it found. In the log a closest hit takes three words
/// (the key and tag, `t` and `b1`, `b2` and `prim`) and a shadow ray one (the key, its result
/// in the tag): shadow rays are about half of a tree's rays, and with every op 24 bytes the
/// logs were most of the cache's memory and of what a render that records them writes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Op {
    pub(super) key: u64,
    /// Closest hit: `t`, barycentrics and primitive (`MISS`, or a sphere with `SPHERE` set).
    /// Shadow ray: `prim` is `CLEAR` or `BLOCKED`.
    pub(super) t: f32,
    pub(super) b1: f32,
    pub(super) b2: f32,
    pub(super) prim: u32,
}

pub(super) const MISS: u32 = u32::MAX;

pub(super) const CLEAR: u32 = u32::MAX - 1;

pub(super) const BLOCKED: u32 = u32::MAX - 2;

pub(super) const SPHERE: u32 = 1 << 31;

/// The low bits of an op's first word: what kind of op it is (keys have them zero, [`log_key`]).
pub(super) const TAG_MASK: u64 = 3;

pub(super) const TAG_HIT: u64 = 0;

pub(super) const TAG_CLEAR: u64 = 1;

pub(super) const TAG_BLOCKED: u64 = 2;

impl Op {
    /// The op's words in the log, and how many of the three it takes.
    #[inline]
    pub(super) fn words(&self) -> ([u64; 3], usize) {
        let pair = |a: u32, b: u32| a as u64 | (b as u64) << 32;
        match self.prim {
            CLEAR => ([self.key | TAG_CLEAR, 0, 0], 1),
            BLOCKED => ([self.key | TAG_BLOCKED, 0, 0], 1),
            prim => (
                [
                    self.key | TAG_HIT,
                    pair(self.t.to_bits(), self.b1.to_bits()),
                    pair(self.b2.to_bits(), prim),
                ],
                3,
            ),
        }
    }

    /// The op starting at word `at` of a log, and its length in words (None past the end).
    #[inline]
    pub(super) fn read(log: &[u64], at: usize) -> Option<(Op, usize)> {
        let first = *log.get(at)?;
        let key = first & !TAG_MASK;
        match first & TAG_MASK {
            TAG_CLEAR => Some((Op::shadow(key, false), 1)),
            TAG_BLOCKED => Some((Op::shadow(key, true), 1)),
            TAG_HIT => {
                let (a, b) = (*log.get(at + 1)?, *log.get(at + 2)?);
                let f = |w: u64| f32::from_bits(w as u32);
                let op = Op {
                    key,
                    t: f(a),
                    b1: f(a >> 32),
                    b2: f(b),
                    prim: (b >> 32) as u32,
                };
                Some((op, 3))
            }
            _ => None,
        }
    }

    pub(super) fn from_hit(key: u64, hit: Option<Hit>) -> Option<Op> {
        let Some(h) = hit else {
            return Some(Op {
                key,
                t: 0.0,
                b1: 0.0,
                b2: 0.0,
                prim: MISS,
            });
        };
        let prim = match h.prim {
            PrimRef::Triangle(i) if i < SPHERE => i,
            PrimRef::Sphere(i) if i < SPHERE - 3 => i | SPHERE,
            // An index that does not fit the encoding: not logged.
            _ => return None,
        };
        Some(Op {
            key,
            t: h.t,
            b1: h.b1,
            b2: h.b2,
            prim,
        })
    }

    pub(super) fn shadow(key: u64, blocked: bool) -> Op {
        Op {
            key,
            t: 0.0,
            b1: 0.0,
            b2: 0.0,
            prim: if blocked { BLOCKED } else { CLEAR },
        }
    }

    pub(super) fn is_shadow(&self) -> bool {
        self.prim == CLEAR || self.prim == BLOCKED
    }

    pub(super) fn hit(&self) -> Option<Hit> {
        let prim = match self.prim {
            MISS => return None,
            p if p & SPHERE != 0 => PrimRef::Sphere(p & !SPHERE),
            p => PrimRef::Triangle(p),
        };
        Some(Hit {
            t: self.t,
            prim,
            b1: self.b1,
            b2: self.b2,
        })
    }
}

/// 64-bit hash of a ray's bits (and a kind word: closest hit, or shadow ray with its `t_max`).
/// The seven words are packed into four 64-bit lanes, each multiplied by its own odd
/// constant (a bijection, so a change confined to one lane always changes the hash), rotated
/// apart and finalised with splitmix64's mixer. The four products are independent, so they
/// overlap, where a chain of seven multiply steps (the key is computed for every ray of
/// every logged tree) took about 3% of a camera move's full-resolution pass.
#[inline]
pub(super) fn ray_key(ray: &Ray, extra: u32) -> u64 {
    let pair = |a: f32, b: f32| a.to_bits() as u64 | (b.to_bits() as u64) << 32;
    let lanes = [
        pair(ray.o.x, ray.o.y),
        pair(ray.o.z, ray.d.x),
        pair(ray.d.y, ray.d.z),
        extra as u64,
    ];
    const K: [u64; 4] = [
        0x243F_6A88_85A3_08D3,
        0x1319_8A2E_0370_7344,
        0xA409_3822_299F_31D0,
        0x082E_FA98_EC4E_6C89,
    ];
    const M: [u64; 4] = [
        0x9E37_79B9_7F4A_7C15,
        0xC2B2_AE3D_27D4_EB4F,
        0x1656_67B1_9E37_79F9,
        0xD6E8_FEB8_6659_FD93,
    ];
    let mut h = 0u64;
    for k in 0..4 {
        h ^= ((lanes[k] ^ K[k]).wrapping_mul(M[k])).rotate_left(16 * k as u32);
    }
    // splitmix64's finaliser.
    h = (h ^ (h >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h = (h ^ (h >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    h ^ (h >> 31)
}

/// [`ray_key`] with the low bits cleared for the op's tag: the logged key, 62 bits.
#[inline]
pub(super) fn log_key(ray: &Ray, extra: u32) -> u64 {
    ray_key(ray, extra) & !TAG_MASK
}

/// Kind word of a closest-hit query (shadow queries use their `t_max` bits, never this: a
/// `t_max` is a positive float, whose bits are below 0x7f80_0001).
pub(super) const CLOSEST: u32 = u32::MAX;

/// Pixel (x, y)'s log, valid when `epoch` equals the cache's.
#[derive(Clone, Debug, Default)]
pub(super) struct Entry {
    pub(super) epoch: u32,
    /// The ops, as [`Op::words`].
    pub(super) ops: Vec<u64>,
}
