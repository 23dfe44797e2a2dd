//! Watertight ray/triangle intersection (Woop, Benthin and Wald, JCGT 2013), in the form of
//! pbrt-v4 (section 6.5.3): edge functions computed after a per-ray shear, a double-precision
//! retry when an edge function is exactly zero, and a conservative lower bound on t so a ray
//! leaving a surface cannot hit it again through rounding.

use crate::math::float::gamma;
use glam::Vec3;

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

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn occlusion_decides_like_the_closest_hit_test() {
        // Random rays and triangles, including origins on and near the plane and t_max at
        // the hit: the occlusion test must agree with intersect_triangle every time.
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut f = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 40) as f32 / (1u64 << 23) as f32 - 1.0
        };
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
}
