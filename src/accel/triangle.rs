//! Watertight ray/triangle intersection (Woop, Benthin and Wald, JCGT 2013), in the form of
//! pbrt-v4 (section 6.5.3): edge functions computed after a per-ray shear, a double-precision
//! retry when an edge function is exactly zero, and a conservative lower bound on t so a ray
//! leaving a surface cannot hit it again through rounding.

use super::set_bits;
use crate::math::float::gamma;
use glam::Vec3;
use wide::f32x8;

/// Per-ray constants of the watertight test: the dominant axis permutation and the shear.
#[derive(Clone, Copy, Debug)]
pub struct TriRay {
    pub o: Vec3,
    d: Vec3,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl TriRay {
    pub fn new(o: Vec3, d: Vec3) -> Self {
        let a = d.abs();
        let kz = if a.x > a.y {
            if a.x > a.z { 0 } else { 2 }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        // A zero direction (rejected at scene build for cameras, guarded in spawners) would
        // make sz infinite; every edge test then fails and the ray hits nothing.
        let sz = 1.0 / d[kz];
        Self {
            o,
            d,
            kx,
            ky,
            kz,
            sx: -d[kx] * sz,
            sy: -d[ky] * sz,
            sz,
        }
    }
}

/// The distance along `o + t d` to the plane of (p0, p1, p2), in f64, when it is clearly
/// positive. The f32 inputs convert exactly, and their differences and products are exact or
/// nearly so in f64, so the sign is reliable unless `o` lies within ~1e-15 relative of the
/// plane; those (a ray starting on the surface it would hit) are rejected like pbrt does.
#[inline(never)]
fn plane_distance_f64(o: Vec3, d: Vec3, p0: Vec3, p1: Vec3, p2: Vec3) -> Option<f32> {
    let (o, d) = (o.as_dvec3(), d.as_dvec3());
    let (p0, p1, p2) = (p0.as_dvec3(), p1.as_dvec3(), p2.as_dvec3());
    let n = (p1 - p0).cross(p2 - p0);
    let to = p0 - o;
    let t = n.dot(to) / n.dot(d);
    let scale = to.length().max((p1 - o).length()).max((p2 - o).length()) / d.length();
    (t > 1e-12 * scale && t.is_finite()).then_some(t as f32)
}

impl TriRay {
    /// The ray direction.
    #[inline(always)]
    pub fn d(&self) -> Vec3 {
        self.d
    }
}

/// A hit on a triangle: distance and barycentrics (`b0` weights vertex 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriHit {
    pub t: f32,
    pub b0: f32,
    pub b1: f32,
    pub b2: f32,
}

#[inline(always)]
fn difference_of_products(a: f32, b: f32, c: f32, d: f32) -> f32 {
    let cd = c * d;
    let err = (-c).mul_add(d, cd);
    let dop = a.mul_add(b, -cd);
    dop + err
}

/// Intersects the triangle (p0, p1, p2) with the ray in (0, t_max).
#[inline(always)]
pub fn intersect_triangle(r: &TriRay, p0: Vec3, p1: Vec3, p2: Vec3, t_max: f32) -> Option<TriHit> {
    triangle_test::<false>(r, p0, p1, p2, t_max)
}

/// Whether the triangle blocks the ray in (0, t_max): [`intersect_triangle`]'s decision
/// without its results (for shadow rays, the sign and range of t are decided before the
/// division, and no barycentrics are formed).
#[inline(always)]
pub fn occludes_triangle(r: &TriRay, p0: Vec3, p1: Vec3, p2: Vec3, t_max: f32) -> bool {
    triangle_test::<true>(r, p0, p1, p2, t_max).is_some()
}

/// The watertight test; `ANY` (occlusion) returns a placeholder hit without dividing.
#[inline(always)]
fn triangle_test<const ANY: bool>(r: &TriRay, p0: Vec3, p1: Vec3, p2: Vec3, t_max: f32) -> Option<TriHit> {
    let (kx, ky, kz) = (r.kx, r.ky, r.kz);
    let a = p0 - r.o;
    let b = p1 - r.o;
    let c = p2 - r.o;
    let (az, bz, cz) = (a[kz], b[kz], c[kz]);
    let ax = a[kx] + r.sx * az;
    let ay = a[ky] + r.sy * az;
    let bx = b[kx] + r.sx * bz;
    let by = b[ky] + r.sy * bz;
    let cx = c[kx] + r.sx * cz;
    let cy = c[ky] + r.sy * cz;

    let mut e0 = difference_of_products(bx, cy, by, cx);
    let mut e1 = difference_of_products(cx, ay, cy, ax);
    let mut e2 = difference_of_products(ax, by, ay, bx);
    if e0 == 0.0 || e1 == 0.0 || e2 == 0.0 {
        // Exactly on an edge in single precision: decide in double precision so that of two
        // triangles sharing the edge, exactly one reports the hit.
        e0 = (bx as f64 * cy as f64 - by as f64 * cx as f64) as f32;
        e1 = (cx as f64 * ay as f64 - cy as f64 * ax as f64) as f32;
        e2 = (ax as f64 * by as f64 - ay as f64 * bx as f64) as f32;
    }
    if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
        return None;
    }
    let det = e0 + e1 + e2;
    if det == 0.0 {
        return None;
    }
    let az = az * r.sz;
    let bz = bz * r.sz;
    let cz = cz * r.sz;
    let t_scaled = e0 * az + e1 * bz + e2 * cz;
    // Beyond t_max: a miss. (A negative t is not rejected here: see the bound below.)
    if (det < 0.0 && t_scaled < t_max * det) || (det > 0.0 && t_scaled > t_max * det) {
        return None;
    }

    // Conservative bound on t's rounding error (pbrt-v4 6.8.4), times |det|.
    let max_zt = az.abs().max(bz.abs()).max(cz.abs());
    let max_xt = ax.abs().max(bx.abs()).max(cx.abs());
    let max_yt = ay.abs().max(by.abs()).max(cy.abs());
    let delta_z = gamma(3) * max_zt;
    let delta_x = gamma(5) * (max_xt + max_zt);
    let delta_y = gamma(5) * (max_yt + max_zt);
    let delta_e = 2.0 * (gamma(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
    let max_e = e0.abs().max(e1.abs()).max(e2.abs());
    let delta_t_det = 3.0 * (gamma(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e);
    if ANY {
        // t = t_scaled / det and delta_t = delta_t_det / |det|: compare before dividing.
        let t_signed = if det < 0.0 { -t_scaled } else { t_scaled };
        // See the closest-hit path below for the NaN test and the uncertain band.
        if t_signed.is_nan() || t_signed < -delta_t_det {
            return None;
        }
        if t_signed <= delta_t_det && plane_distance_f64(r.o, r.d(), p0, p1, p2).is_none_or(|t| t > t_max) {
            return None;
        }
        return Some(TriHit {
            t: 0.0,
            b0: 0.0,
            b1: 0.0,
            b2: 0.0,
        });
    }
    let inv_det = 1.0 / det;
    let mut t = t_scaled * inv_det;
    let delta_t = delta_t_det * inv_det.abs();
    // A ray with a zero, NaN or infinite direction makes every edge function NaN, and NaN
    // passes all the sign tests above: without the NaN test it would hit at distance NaN.
    if t.is_nan() || t < -delta_t {
        return None;
    }
    if t <= delta_t {
        // The sign of t is uncertain in f32. pbrt rejects these hits, which is right for a ray
        // leaving this very triangle (its true t is <= 0) but leaks rays through a triangle
        // seen almost edge-on from afar: det is then tiny and delta_t can exceed t many times
        // (the stress suite found one escape in 10^7 rays from inside spot.obj, at t = 0.42
        // with delta_t ~ 2). The edge functions have already decided that the ray crosses
        // the triangle (so watertightness is kept); decide the distance in f64 instead.
        t = plane_distance_f64(r.o, r.d(), p0, p1, p2)?;
    }
    if t > t_max {
        return None;
    }
    Some(TriHit {
        t,
        b0: e0 * inv_det,
        b1: e1 * inv_det,
        b2: e2 * inv_det,
    })
}

/// The hit point rebuilt from barycentrics (more accurate than `o + t d`) and its absolute
/// error bound per axis (pbrt-v4 6.8.5).
#[inline]
pub fn hit_point(p0: Vec3, p1: Vec3, p2: Vec3, h: &TriHit) -> (Vec3, Vec3) {
    let p = h.b0 * p0 + h.b1 * p1 + h.b2 * p2;
    let err = gamma(7) * ((h.b0 * p0).abs() + (h.b1 * p1).abs() + (h.b2 * p2).abs());
    (p, err)
}

/// Lanes of a [`TriBlock`]: a BVH leaf holds at most this many triangles.
pub const BLOCK_LANES: usize = 8;

/// The triangles of one BVH leaf as structure-of-arrays rows (p0 x, y, z, p1 x, y, z, p2 x,
/// y, z), one triangle per lane, so [`occludes_block`] and [`intersect_block`] test a whole
/// leaf in one pass of eight-lane vector arithmetic. Lanes past the leaf's count are NaN and
/// masked off. (No `PartialEq`: the NaN padding would make equal blocks compare unequal;
/// compare [`TriBlock::triangle`]s.)
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub struct TriBlock {
    rows: [[f32; BLOCK_LANES]; 9],
}

impl TriBlock {
    /// The block of up to [`BLOCK_LANES`] triangles (extra ones are ignored).
    pub fn new(tris: &[[Vec3; 3]]) -> TriBlock {
        let mut rows = [[f32::NAN; BLOCK_LANES]; 9];
        for (lane, t) in tris.iter().take(BLOCK_LANES).enumerate() {
            for (v, p) in t.iter().enumerate() {
                for axis in 0..3 {
                    rows[3 * v + axis][lane] = p[axis];
                }
            }
        }
        TriBlock { rows }
    }

    /// The vertices of lane `lane`, bit for bit as they were given.
    #[inline(always)]
    pub fn triangle(&self, lane: usize) -> [Vec3; 3] {
        std::array::from_fn(|v| {
            Vec3::new(
                self.rows[3 * v][lane],
                self.rows[3 * v + 1][lane],
                self.rows[3 * v + 2][lane],
            )
        })
    }
}

/// Whether one of the first `count` triangles of `b` blocks the ray in (0, t_max): the
/// decision [`occludes_triangle`] gives for each, lane by lane.
#[inline(always)]
pub fn occludes_block(r: &TriRay, b: &TriBlock, count: u32, t_max: f32) -> bool {
    let count = count.min(BLOCK_LANES as u32);
    if !SIMD_BLOCKS {
        return (0..count as usize).any(|l| {
            let p = b.triangle(l);
            occludes_triangle(r, p[0], p[1], p[2], t_max)
        });
    }
    let lanes = block_lanes::<true>(r, b, count, t_max);
    if lanes.sure != 0 {
        return true;
    }
    // Lanes the vector pass cannot settle (an edge function exactly zero, or a distance
    // within its error bound of zero): the scalar test, which retries them in double precision.
    set_bits(lanes.unsure).any(|l| {
        let p = b.triangle(l);
        occludes_triangle(r, p[0], p[1], p[2], t_max)
    })
}

/// The closest hit in (0, t_max) among the first `count` triangles of `b`, with its lane:
/// the hit [`intersect_triangle`] gives when run over the lanes in order, each with the
/// distance of the hit before it as its limit (so of equal distances the last lane wins).
#[inline(always)]
pub fn intersect_block(r: &TriRay, b: &TriBlock, count: u32, t_max: f32) -> Option<(u32, TriHit)> {
    intersect_block_where(r, b, count, t_max, |_, _| true)
}

/// [`intersect_block`] counting only the hits `keep(lane, hit)` accepts (a cut-out's or a
/// culled back face's hits are not hits): the lanes are still decided in one vector pass,
/// and a rejected lane leaves the limit where it was.
#[inline(always)]
pub fn intersect_block_where(
    r: &TriRay,
    b: &TriBlock,
    count: u32,
    t_max: f32,
    keep: impl Fn(u32, &TriHit) -> bool,
) -> Option<(u32, TriHit)> {
    let scalar = |l: usize, t_max: f32| {
        let p = b.triangle(l);
        intersect_triangle(r, p[0], p[1], p[2], t_max)
    };
    let mut best: Option<(u32, TriHit)> = None;
    let mut limit = t_max;
    let count = count.min(BLOCK_LANES as u32);
    if !SIMD_BLOCKS {
        for l in 0..count as usize {
            if let Some(h) = scalar(l, limit)
                && keep(l as u32, &h)
            {
                limit = h.t;
                best = Some((l as u32, h));
            }
        }
        return best;
    }
    let lanes = block_lanes::<false>(r, b, count, t_max);
    let m = lanes.sure | lanes.unsure;
    if m == 0 {
        return None;
    }
    let t = lanes.t.to_array();
    for l in set_bits(m) {
        // A sure lane was decided against t_max; after a nearer lane, against its distance
        // only by the scalar test (whose range test runs before its division).
        let hit = if lanes.sure & (1 << l) != 0 && best.is_none() {
            Some({
                let (e, inv) = (lanes.e.map(|e| e.to_array()[l]), lanes.inv_det.to_array()[l]);
                TriHit {
                    t: t[l],
                    b0: e[0] * inv,
                    b1: e[1] * inv,
                    b2: e[2] * inv,
                }
            })
        } else {
            scalar(l, limit)
        };
        if let Some(h) = hit
            && keep(l as u32, &h)
        {
            limit = h.t;
            best = Some((l as u32, h));
        }
    }
    best
}

/// Whether a hit in (0, t_max) that `keep` accepts lies among the first `count` triangles of
/// `b` (the any-hit form of [`intersect_block_where`]).
#[inline(always)]
pub fn occludes_block_where(
    r: &TriRay,
    b: &TriBlock,
    count: u32,
    t_max: f32,
    keep: impl Fn(u32, &TriHit) -> bool,
) -> bool {
    let count = count.min(BLOCK_LANES as u32);
    let scalar = |l: usize| {
        let p = b.triangle(l);
        intersect_triangle(r, p[0], p[1], p[2], t_max).is_some_and(|h| keep(l as u32, &h))
    };
    if !SIMD_BLOCKS {
        return (0..count as usize).any(scalar);
    }
    let lanes = block_lanes::<false>(r, b, count, t_max);
    let (t, inv) = (lanes.t.to_array(), lanes.inv_det.to_array());
    let e = lanes.e.map(|e| e.to_array());
    set_bits(lanes.sure).any(|l| {
        let h = TriHit {
            t: t[l],
            b0: e[0][l] * inv[l],
            b1: e[1][l] * inv[l],
            b2: e[2][l] * inv[l],
        };
        keep(l as u32, &h)
    }) || set_bits(lanes.unsure).any(scalar)
}

/// The vector form is only bit-identical to the scalar test where `mul_add` is one fused
/// instruction on both (without FMA, `wide` rounds twice and `f32::mul_add` is exact). Only
/// x86's `fma` feature is checked: other targets (aarch64 would qualify) take the scalar loop.
const SIMD_BLOCKS: bool = cfg!(target_feature = "fma");

/// What the vector pass over a block decided: `sure` lanes hit (for the closest-hit form,
/// at distance `t`, within t_max), `unsure` lanes need the scalar test, the rest miss.
struct BlockLanes {
    sure: u32,
    unsure: u32,
    t: f32x8,
    e: [f32x8; 3],
    inv_det: f32x8,
}

/// [`triangle_test`] on eight lanes: the same operations in the same order, so every lane it
/// settles gets the scalar test's answer bit for bit. Where the scalar test branches into
/// double precision (an edge function exactly zero, or t within its error bound of zero) the
/// lane is left unsure. NaN lanes (padding, or NaN input) end with a NaN distance and miss,
/// as in the scalar test, whatever the vector min / max made of the NaN error bounds.
#[inline(always)]
fn block_lanes<const ANY: bool>(r: &TriRay, b: &TriBlock, count: u32, t_max: f32) -> BlockLanes {
    let (kx, ky, kz) = (r.kx, r.ky, r.kz);
    let row = |v: usize, k: usize| f32x8::from_array(b.rows[3 * v + k]) - f32x8::splat(r.o[k]);
    let (sx, sy) = (f32x8::splat(r.sx), f32x8::splat(r.sy));
    let (az, bz, cz) = (row(0, kz), row(1, kz), row(2, kz));
    let ax = row(0, kx) + sx * az;
    let ay = row(0, ky) + sy * az;
    let bx = row(1, kx) + sx * bz;
    let by = row(1, ky) + sy * bz;
    let cx = row(2, kx) + sx * cz;
    let cy = row(2, ky) + sy * cz;
    let dop = |a: f32x8, b: f32x8, c: f32x8, d: f32x8| {
        let cd = c * d;
        let err = (-c).mul_add(d, cd);
        a.mul_add(b, -cd) + err
    };
    let e0 = dop(bx, cy, by, cx);
    let e1 = dop(cx, ay, cy, ax);
    let e2 = dop(ax, by, ay, bx);
    let zero = f32x8::ZERO;
    let valid = (1u32 << count.min(BLOCK_LANES as u32)) - 1;
    let zero_edge = (e0.simd_eq(zero) | e1.simd_eq(zero) | e2.simd_eq(zero)).to_bitmask() & valid;
    let neg = e0.simd_lt(zero) | e1.simd_lt(zero) | e2.simd_lt(zero);
    let pos = e0.simd_gt(zero) | e1.simd_gt(zero) | e2.simd_gt(zero);
    let det = e0 + e1 + e2;
    let az = az * f32x8::splat(r.sz);
    let bz = bz * f32x8::splat(r.sz);
    let cz = cz * f32x8::splat(r.sz);
    let t_scaled = e0 * az + e1 * bz + e2 * cz;
    let tmd = f32x8::splat(t_max) * det;
    let beyond = (det.simd_lt(zero) & t_scaled.simd_lt(tmd)) | (det.simd_gt(zero) & t_scaled.simd_gt(tmd));
    // Crosses the triangle's edges, not degenerate, not beyond t_max.
    let crossing = !((neg & pos) | det.simd_eq(zero) | beyond).to_bitmask() & valid & !zero_edge;
    if crossing == 0 {
        // No lane can be kept, so the error bounds below would decide nothing: most leaves a
        // ray visits it misses (the boxes of a room's walls hold every other ray).
        return BlockLanes {
            sure: 0,
            unsure: zero_edge,
            t: zero,
            e: [zero; 3],
            inv_det: zero,
        };
    }

    let max_zt = az.abs().fast_max(bz.abs()).fast_max(cz.abs());
    let max_xt = ax.abs().fast_max(bx.abs()).fast_max(cx.abs());
    let max_yt = ay.abs().fast_max(by.abs()).fast_max(cy.abs());
    let g = |n: i32| f32x8::splat(gamma(n));
    let delta_z = g(3) * max_zt;
    let delta_x = g(5) * (max_xt + max_zt);
    let delta_y = g(5) * (max_yt + max_zt);
    let delta_e = f32x8::splat(2.0) * (g(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
    let max_e = e0.abs().fast_max(e1.abs()).fast_max(e2.abs());
    let delta_t_det = f32x8::splat(3.0) * (g(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e);
    // The scalar test's comparisons, negated where it branches on them, so that a NaN
    // bound decides as it does there.
    if ANY {
        let t_signed = det.simd_lt(zero).select(-t_scaled, t_scaled);
        let rejected = (t_signed.simd_ne(t_signed) | t_signed.simd_lt(-delta_t_det)).to_bitmask();
        let band = t_signed.simd_le(delta_t_det).to_bitmask();
        let kept = crossing & !rejected;
        return BlockLanes {
            sure: kept & !band,
            unsure: (kept & band) | zero_edge,
            t: zero,
            e: [zero; 3],
            inv_det: zero,
        };
    }
    let inv_det = f32x8::ONE / det;
    let t = t_scaled * inv_det;
    let delta_t = delta_t_det * inv_det.abs();
    let rejected = (t.simd_ne(t) | t.simd_lt(-delta_t)).to_bitmask();
    let band = t.simd_le(delta_t).to_bitmask();
    let beyond = t.simd_gt(f32x8::splat(t_max)).to_bitmask();
    let kept = crossing & !rejected;
    BlockLanes {
        sure: kept & !band & !beyond,
        unsure: (kept & band) | zero_edge,
        t,
        e: [e0, e1, e2],
        inv_det,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::unit_stream;

    fn tri() -> (Vec3, Vec3, Vec3) {
        (
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        )
    }

    #[test]
    fn hits_inside_misses_outside() {
        let (a, b, c) = tri();
        let r = TriRay::new(Vec3::new(0.0, 0.0, -3.0), Vec3::Z);
        let h = intersect_triangle(&r, a, b, c, 10.0).expect("hit");
        assert!((h.t - 3.0).abs() < 1e-6);
        assert!((h.b0 + h.b1 + h.b2 - 1.0).abs() < 1e-6);
        let r = TriRay::new(Vec3::new(2.0, 0.0, -3.0), Vec3::Z);
        assert!(intersect_triangle(&r, a, b, c, 10.0).is_none());
        // Behind the origin and beyond t_max are misses.
        let r = TriRay::new(Vec3::new(0.0, 0.0, 3.0), Vec3::Z);
        assert!(intersect_triangle(&r, a, b, c, 10.0).is_none());
        let r = TriRay::new(Vec3::new(0.0, 0.0, -3.0), Vec3::Z);
        assert!(intersect_triangle(&r, a, b, c, 2.0).is_none());
    }

    /// [`unit_stream`] mapped to [-1, 1) (exactly: `2 n / 2^24 - 1` is `n / 2^23 - 1`).
    fn uniform(seed: u64) -> impl FnMut() -> f32 {
        let mut u = unit_stream(seed);
        move || 2.0 * u() - 1.0
    }

    #[test]
    fn occlusion_decides_like_the_closest_hit_test() {
        // Random rays and triangles, including origins on and near the plane and t_max at
        // the hit: the occlusion test must agree with intersect_triangle every time.
        let mut f = uniform(0x9e37_79b9_7f4a_7c15);
        let mut hits = 0;
        for i in 0..200_000 {
            let p = [
                Vec3::new(f(), f(), f()),
                Vec3::new(f(), f(), f()),
                Vec3::new(f(), f(), f()),
            ];
            let o = if i % 4 == 0 {
                // On the triangle's plane, as a ray leaving the surface starts.
                let (u, v) = (f().abs() * 0.5, f().abs() * 0.5);
                p[0] + u * (p[1] - p[0]) + v * (p[2] - p[0])
            } else {
                Vec3::new(f(), f(), f()) * 3.0
            };
            let d = Vec3::new(f(), f(), f());
            let r = TriRay::new(o, d);
            let full = intersect_triangle(&r, p[0], p[1], p[2], f32::INFINITY);
            let t_max = match (full, i % 3) {
                (Some(h), 0) => h.t,
                (Some(h), 1) => h.t * 0.999,
                _ => 10.0,
            };
            let want = intersect_triangle(&r, p[0], p[1], p[2], t_max).is_some();
            assert_eq!(occludes_triangle(&r, p[0], p[1], p[2], t_max), want, "ray {i}");
            hits += want as u32;
        }
        assert!(hits > 10_000, "{hits}");
    }

    #[test]
    fn shared_edge_is_hit_exactly_once_or_more_never_zero() {
        // Two triangles sharing the edge x = 0; rays aimed exactly at the edge.
        let (p, q) = (Vec3::new(0.0, -1.0, 0.0), Vec3::new(0.0, 1.0, 0.0));
        let l = Vec3::new(-1.0, 0.0, 0.0);
        let rgt = Vec3::new(1.0, 0.0, 0.0);
        for i in 0..200 {
            let y = -0.99 + i as f32 * 0.0099;
            let r = TriRay::new(Vec3::new(0.0, y, -1.0), Vec3::new(0.0, 0.0, 1.0));
            let hits = intersect_triangle(&r, p, q, l, 10.0).is_some() as u32
                + intersect_triangle(&r, q, p, rgt, 10.0).is_some() as u32;
            assert!(hits >= 1, "ray at y={y} leaked through the shared edge");
        }
    }

    /// A block test must give, for any leaf, the answer of the scalar test run over its
    /// triangles in order: the same hit bits (distance and barycentrics), the same lane, and
    /// the same occlusion decision.
    #[test]
    fn block_tests_match_the_scalar_test_lane_by_lane() {
        let mut f = uniform(0x2545_f491_4f6c_dd1d);
        // Small integer coordinates make edge functions exactly zero (rays through vertices and
        // along shared edges), which the vector pass must leave to the scalar test.
        let grid =
            |f: &mut dyn FnMut() -> f32| Vec3::new((f() * 3.0).round(), (f() * 3.0).round(), (f() * 3.0).round());
        let (mut hits, mut occluded, mut lanes_seen, mut deferred) = (0u32, 0u32, 0u32, 0u32);
        for i in 0..60_000u32 {
            let count = 1 + i % 8;
            let on_grid = i % 5 == 0;
            let tris: Vec<[Vec3; 3]> = (0..count)
                .map(|k| {
                    if on_grid {
                        [grid(&mut f), grid(&mut f), grid(&mut f)]
                    } else if k == 1 && i % 7 == 0 {
                        // A degenerate (zero-area) triangle.
                        let p = Vec3::new(f(), f(), f());
                        [p, p * 2.0, p * 3.0]
                    } else {
                        [
                            Vec3::new(f(), f(), f()),
                            Vec3::new(f(), f(), f()),
                            Vec3::new(f(), f(), f()),
                        ]
                    }
                })
                .collect();
            let o = match i % 4 {
                // On a triangle's plane, as a ray leaving the surface starts.
                0 => {
                    let t = &tris[(i as usize / 4) % tris.len()];
                    let (u, v) = (f().abs() * 0.5, f().abs() * 0.5);
                    t[0] + u * (t[1] - t[0]) + v * (t[2] - t[0])
                }
                1 if on_grid => grid(&mut f),
                _ => Vec3::new(f(), f(), f()) * 3.0,
            };
            let d = match i % 11 {
                0 if on_grid => grid(&mut f) - o,
                1 => Vec3::new(f32::NAN, 0.0, 1.0),
                _ => Vec3::new(f(), f(), f()),
            };
            let r = TriRay::new(o, d);
            let t_max = match i % 3 {
                0 => f32::INFINITY,
                1 => 1.0,
                _ => f().abs() * 4.0,
            };
            let block = TriBlock::new(&tris);
            for (l, t) in tris.iter().enumerate() {
                assert_eq!(block.triangle(l), *t);
            }
            let mut want = None;
            let mut limit = t_max;
            for (l, t) in tris.iter().enumerate() {
                if let Some(h) = intersect_triangle(&r, t[0], t[1], t[2], limit) {
                    limit = h.t;
                    want = Some((l as u32, h));
                }
            }
            let got = intersect_block(&r, &block, count, t_max);
            let bits = |h: Option<(u32, TriHit)>| h.map(|(l, h)| (l, [h.t, h.b0, h.b1, h.b2].map(f32::to_bits)));
            assert_eq!(bits(got), bits(want), "ray {i}: closest hit");
            let any = tris.iter().any(|t| occludes_triangle(&r, t[0], t[1], t[2], t_max));
            assert_eq!(occludes_block(&r, &block, count, t_max), any, "ray {i}: occlusion");
            // A block read with a smaller count ignores the lanes past it.
            if count > 1 {
                let fewer = tris[..count as usize - 1]
                    .iter()
                    .any(|t| occludes_triangle(&r, t[0], t[1], t[2], t_max));
                assert_eq!(occludes_block(&r, &block, count - 1, t_max), fewer, "ray {i}: count");
            }
            hits += want.is_some() as u32;
            occluded += any as u32;
            lanes_seen += count;
            deferred += block_lanes::<false>(&r, &block, count, t_max).unsure.count_ones();
        }
        assert!(hits > 5_000 && occluded > 5_000, "{hits} hits, {occluded} occluded");
        assert!(lanes_seen > 200_000);
        // Both the vector pass's own decisions and the scalar retries were exercised.
        assert!(
            !SIMD_BLOCKS || deferred > 1_000,
            "{deferred} lanes left to the scalar test"
        );
    }

    /// The vector pass must settle the ordinary lanes itself (else the block test is just
    /// the scalar one), and leave the exact-zero edge functions to the scalar test.
    #[test]
    fn the_vector_pass_settles_ordinary_lanes_and_defers_exact_edges() {
        // A count past the block's lanes reads as the whole block, on either path.
        let t = [
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let full = TriBlock::new(&[t; BLOCK_LANES]);
        let r = TriRay::new(Vec3::new(0.1, 0.0, -3.0), Vec3::Z);
        assert!(occludes_block(&r, &full, 99, f32::INFINITY));
        assert_eq!(intersect_block(&r, &full, 99, f32::INFINITY).map(|h| h.0), Some(7));
        if !SIMD_BLOCKS {
            // Built without FMA: the block tests are the scalar loop (checked above).
            return;
        }
        let t = [
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let block = TriBlock::new(&[t, t]);
        // Through the interior: settled by the vector pass, both lanes.
        let inside = TriRay::new(Vec3::new(0.1, 0.0, -3.0), Vec3::Z);
        let l = block_lanes::<false>(&inside, &block, 2, f32::INFINITY);
        assert_eq!((l.sure, l.unsure), (0b11, 0));
        let l = block_lanes::<true>(&inside, &block, 2, f32::INFINITY);
        assert_eq!((l.sure, l.unsure), (0b11, 0));
        // Through a vertex: an edge function is exactly zero.
        let vertex = TriRay::new(Vec3::new(0.0, 1.0, -3.0), Vec3::Z);
        let l = block_lanes::<false>(&vertex, &block, 2, f32::INFINITY);
        assert_eq!((l.sure, l.unsure), (0, 0b11));
        // Outside, or only one lane counted: a miss, padding never reported.
        let outside = TriRay::new(Vec3::new(3.0, 0.0, -3.0), Vec3::Z);
        let l = block_lanes::<true>(&outside, &block, 2, f32::INFINITY);
        assert_eq!((l.sure, l.unsure), (0, 0));
        let l = block_lanes::<true>(&inside, &block, 1, f32::INFINITY);
        assert_eq!((l.sure, l.unsure), (0b1, 0));
        assert_eq!(
            intersect_block(&inside, &block, 2, f32::INFINITY).map(|h| h.0),
            Some(1),
            "ties: last lane"
        );
    }
}
