//! Precise ray/sphere intersection (Haines, Guenther and Akenine-Moller, "Precision
//! Improvements for Ray/Sphere Intersection", Ray Tracing Gems ch. 7): the discriminant is
//! computed from the ray's closest approach, not `b^2 - 4ac`, and the second root from
//! `c / q`, avoiding the catastrophic cancellation of the textbook formula the paper uses.

use crate::math::float::gamma;
use glam::Vec3;
use wide::f32x8;

/// The nearest root of the ray (unit `d`) with the sphere in (t_min_bound, t_max), where
/// roots within the rounding error of 0 are rejected so that a ray leaving the surface does
/// not re-hit it ("the right root for rays leaving the surface").
#[inline]
pub fn intersect_sphere(o: Vec3, d: Vec3, center: Vec3, radius: f32, t_max: f32) -> Option<f32> {
    let f = o - center;
    let b = f.dot(d);
    let r2 = radius * radius;
    let c = f.length_squared() - r2;
    // Outside the sphere and moving away: below, `q` would have the sign of `-b` and both
    // roots (`c / q`, `q / a`) would come out negative, so this is the same answer, without
    // the divisions (about half the rays a sphere sees, in a scene of several).
    if b > 0.0 && c > 0.0 {
        return None;
    }
    // A clear miss: the textbook discriminant `c a - b^2` is `a (|l|^2 - r^2)` for the
    // closest-approach vector `l`, and its rounding (with that of `o - center`) is below
    // 1e-6 a (|f|^2 + r^2), as is the precise form's below; a miss by more than
    // `CLEAR_MISS` times that is a miss for the precise form too, so the answer is the
    // same, and most rays a sphere sees skip the precise form's arithmetic. NaN, an
    // overflowing `f` or a zero `d` compare false and take the precise form.
    let a = d.length_squared();
    if c * a - b * b > CLEAR_MISS * a * (f.length_squared() + r2) {
        return None;
    }
    intersect_precise(o, d, center, radius, t_max, f, b, c, a)
}

/// Misses by more than this fraction of `|f|^2 + r^2` (in `|l|^2 - r^2`) are decided by
/// the textbook discriminant: 2^-12, some 250 times the rounding of either form.
const CLEAR_MISS: f32 = 1.0 / 4096.0;

/// [`intersect_sphere`] past its early exits, from `f = o - center`, `b = f . d`,
/// `c = |f|^2 - r^2` and `a = |d|^2`.
#[allow(clippy::too_many_arguments)]
#[inline]
fn intersect_precise(
    o: Vec3,
    d: Vec3,
    center: Vec3,
    radius: f32,
    t_max: f32,
    f: Vec3,
    b: f32,
    c: f32,
    a: f32,
) -> Option<f32> {
    let r2 = radius * radius;
    // The rounding error of `o - center`, recovered exactly (Knuth's TwoSum). For a sphere
    // many radii away it is far larger than the radius' own ulp, and it is first-order in the
    // closest-approach vector below; adding it back keeps the hit/miss decision right for
    // rays grazing a sphere up to ~1e6 radii away (the stress suite's sphere precision test).
    let f_err = two_sum_err(o, -center, f);
    // Closest-approach form of the discriminant, divided through by a. The fused multiply-add
    // leaves only b's own error, which moves the point along d and so changes |l|^2 only to
    // second order.
    let s = -(b / a);
    let l = Vec3::new(s.mul_add(d.x, f.x), s.mul_add(d.y, f.y), s.mul_add(d.z, f.z)) + f_err;
    // One refinement step: b carries an error of about ulp(|f|), i.e. l is off its foot
    // point along d by that much; l . d measures the slip accurately (|l| <~ r) and removing it
    // makes l perpendicular to d again.
    let l = l - (l.dot(d) / a) * d;
    let disc = r2 - l.length_squared();
    if disc < 0.0 {
        return None;
    }
    let sqrt_term = (a * disc).sqrt();
    let q = -(b + sqrt_term.copysign(b));
    if q == 0.0 {
        return None;
    }
    let (mut t0, mut t1) = (c / q, q / a);
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    // Rounding bound on a root: c carries about gamma(4) (|f|^2 + r^2) absolute error.
    let t_eps = gamma(6) * (f.length_squared() + r2) / q.abs() + gamma(3) * t1.abs();
    if t0 > t_eps && t0 < t_max {
        Some(t0)
    } else if t1 > t_eps && t1 < t_max {
        Some(t1)
    } else {
        None
    }
}

/// Up to eight spheres as structure-of-arrays lanes, for deciding the clear misses of all of
/// them in one vector pass ([`SphereLanes::candidates`]); the spheres it leaves are tested by
/// [`intersect_sphere`], which would have rejected the others the same way.
#[derive(Clone, Copy, Debug)]
pub struct SphereLanes {
    center: [f32x8; 3],
    r2: f32x8,
    /// Lanes in use: bit i for sphere i.
    used: u32,
}

impl Default for SphereLanes {
    fn default() -> Self {
        Self {
            center: [f32x8::ZERO; 3],
            r2: f32x8::ZERO,
            used: 0,
        }
    }
}

impl SphereLanes {
    pub const LANES: usize = 8;

    /// The lanes of `spheres` (centre, radius); None for more than [`Self::LANES`].
    pub fn new(spheres: &[(Vec3, f32)]) -> Option<Self> {
        if spheres.len() > Self::LANES {
            return None;
        }
        let lane = |f: &dyn Fn(&(Vec3, f32)) -> f32| {
            let mut a = [0.0f32; 8];
            for (k, s) in spheres.iter().enumerate() {
                a[k] = f(s);
            }
            f32x8::from(a)
        };
        Some(Self {
            center: [lane(&|s| s.0.x), lane(&|s| s.0.y), lane(&|s| s.0.z)],
            r2: lane(&|s| s.1 * s.1),
            used: (1u32 << spheres.len()) - 1,
        })
    }

    /// Bit i set for each sphere i that the ray `o + t d` may hit: not outside and moving
    /// away, and not a clear miss. The lanes do [`intersect_sphere`]'s arithmetic for both
    /// early exits in the same order (so the same lanes are rejected bit for bit).
    #[inline]
    pub fn candidates(&self, o: Vec3, d: Vec3) -> u32 {
        let f = [0, 1, 2].map(|k| f32x8::splat(o[k]) - self.center[k]);
        let dv = d.to_array().map(f32x8::splat);
        let b = f[0] * dv[0] + f[1] * dv[1] + f[2] * dv[2];
        let f2 = f[0] * f[0] + f[1] * f[1] + f[2] * f[2];
        let c = f2 - self.r2;
        let zero = f32x8::ZERO;
        let away = b.simd_gt(zero) & c.simd_gt(zero);
        let a = f32x8::splat(d.length_squared());
        let clear = (c * a - b * b).simd_gt(f32x8::splat(CLEAR_MISS) * a * (f2 + self.r2));
        !(away | clear).to_bitmask() & self.used
    }
}

/// The exact rounding error of `sum = x + y` per component (TwoSum), so `x + y = sum + err`.
#[inline(always)]
fn two_sum_err(x: Vec3, y: Vec3, sum: Vec3) -> Vec3 {
    let yy = sum - x;
    (x - (sum - yy)) + (y - yy)
}

/// The hit point re-projected onto the sphere, its error bound, and the outward normal.
#[inline]
pub fn sphere_hit_point(o: Vec3, d: Vec3, t: f32, center: Vec3, radius: f32) -> (Vec3, Vec3, Vec3) {
    let v = o + t * d - center;
    let len = v.length();
    let n = if len > 0.0 { v / len } else { Vec3::Y };
    let local = radius * n;
    let p = center + local;
    let err = gamma(5) * (local.abs() + p.abs());
    (p, err, n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::unit_stream;

    #[test]
    fn head_on_hit_distance() {
        let t = intersect_sphere(Vec3::new(0.0, 0.0, -5.0), Vec3::Z, Vec3::ZERO, 1.0, 1e30).expect("hit");
        assert!((t - 4.0).abs() < 1e-6);
        // From inside: the far root.
        let t = intersect_sphere(Vec3::ZERO, Vec3::Z, Vec3::ZERO, 1.0, 1e30).expect("hit");
        assert!((t - 1.0).abs() < 1e-6);
        assert!(intersect_sphere(Vec3::new(0.0, 2.0, -5.0), Vec3::Z, Vec3::ZERO, 1.0, 1e30).is_none());
    }

    /// The early exit for rays outside and moving away gives what the full test gives: a
    /// miss there, and the far root for a ray that starts just inside the surface.
    #[test]
    fn rays_moving_away_miss_and_rays_from_just_inside_hit() {
        let (c, r) = (Vec3::new(0.5, -0.25, 2.0), 0.75);
        for i in 0..200 {
            let a = i as f32 * 0.7;
            let n = Vec3::new(a.cos() * (a * 0.3).sin(), (a * 0.3).cos(), a.sin() * (a * 0.3).sin()).normalize();
            let away = (n + 0.3 * Vec3::new(a.sin(), 0.0, a.cos())).normalize();
            assert!(n.dot(away) > 0.0);
            // Leaving the surface, a little outside it: no hit.
            let o = c + n * (r * (1.0 + 1e-5));
            assert_eq!(intersect_sphere(o, away, c, r, 1e30), None, "ray {i}");
            // A little inside it, going in: the far side.
            let o = c + n * (r * (1.0 - 1e-5));
            let t = intersect_sphere(o, -away, c, r, 1e30).expect("exit hit");
            assert!(((o - away * t - c).length() - r).abs() < 1e-5, "ray {i}");
        }
    }

    #[test]
    fn tiny_sphere_far_away_is_hit_precisely() {
        let c = Vec3::new(0.0, 0.0, 1e5);
        let t = intersect_sphere(Vec3::ZERO, Vec3::Z, c, 1e-2, 1e30).expect("no false miss");
        assert!(((t as f64) - (1e5 - 1e-2)).abs() < 0.02);
    }

    /// The clear-miss shortcut never changes an answer: rays aimed at the rim, within a few
    /// multiples of the shortcut's margin inside and outside it, at scales from 1e-3 to 1e5,
    /// give the precise form's answer bit for bit.
    #[test]
    fn the_clear_miss_shortcut_agrees_with_the_precise_form() {
        let mut uniform = unit_stream(0x9e37_79b9_7f4a_7c15u64);
        let (mut shortcut, mut hits) = (0, 0);
        for i in 0..200_000 {
            let scale = 10f32.powf(uniform() * 8.0 - 3.0);
            let center = Vec3::new(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5) * scale * 4.0;
            let radius = scale * (0.05 + uniform());
            let o = Vec3::new(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5) * scale * 20.0;
            // Aim past the centre at a distance around the radius: grazing rays either side.
            let to_c = center - o;
            let side = to_c
                .cross(Vec3::new(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5))
                .normalize_or_zero();
            let miss_by = radius * (1.0 + (uniform() - 0.5) * 0.01 * 2f32.powf(uniform() * 8.0));
            let d = (to_c + side * miss_by).normalize_or_zero();
            if d == Vec3::ZERO {
                continue;
            }
            let f = o - center;
            let (b, c, a) = (f.dot(d), f.length_squared() - radius * radius, d.length_squared());
            let precise = if b > 0.0 && c > 0.0 {
                None
            } else {
                intersect_precise(o, d, center, radius, 1e30, f, b, c, a)
            };
            let fast = intersect_sphere(o, d, center, radius, 1e30);
            assert_eq!(fast.map(f32::to_bits), precise.map(f32::to_bits), "ray {i}");
            hits += fast.is_some() as u32;
            shortcut += (c * a - b * b > CLEAR_MISS * a * (f.length_squared() + radius * radius)) as u32;
        }
        assert!(shortcut > 20_000 && hits > 20_000, "{shortcut} shortcuts, {hits} hits");
    }

    /// The vector pass rejects exactly the lanes whose scalar test takes an early exit, and
    /// every rejected lane is a miss: eight spheres (and fewer), rays from all around them.
    #[test]
    fn sphere_lanes_reject_what_the_scalar_test_rejects() {
        let mut uniform = unit_stream(0x2545_f491_4f6c_dd1du64);
        for count in [0usize, 1, 3, 8] {
            let spheres: Vec<(Vec3, f32)> = (0..count)
                .map(|_| (Vec3::new(uniform(), uniform(), uniform()) * 6.0 - 3.0, 0.1 + uniform()))
                .collect();
            let lanes = SphereLanes::new(&spheres).expect("at most 8");
            let mut kept = 0;
            for k in 0..20_000 {
                let o = Vec3::new(uniform(), uniform(), uniform()) * 10.0 - 5.0;
                let random = Vec3::new(uniform(), uniform(), uniform()) - 0.5;
                // Every other ray aimed near a sphere, so that many are hits or near misses.
                let d = match spheres.get(k / 2 % count.max(1)) {
                    Some(&(c, r)) if k % 2 == 1 => (c + random * 3.0 * r - o).normalize_or_zero(),
                    _ => random.normalize_or_zero(),
                };
                let mask = lanes.candidates(o, d);
                assert_eq!(mask >> count, 0, "no lane past the spheres");
                for (i, &(c, r)) in spheres.iter().enumerate() {
                    let f = o - c;
                    let (b, cc, a) = (f.dot(d), f.length_squared() - r * r, d.length_squared());
                    let early = (b > 0.0 && cc > 0.0) || cc * a - b * b > CLEAR_MISS * a * (f.length_squared() + r * r);
                    assert_eq!(mask & (1 << i) == 0, early, "sphere {i}, ray {o} {d}");
                    if early {
                        assert_eq!(intersect_sphere(o, d, c, r, 1e30), None);
                    }
                    kept += (mask >> i) & 1;
                }
            }
            assert!(count == 0 || kept > 1000, "{count} spheres: {kept} candidates");
        }
        assert!(SphereLanes::new(&[(Vec3::ZERO, 1.0); 9]).is_none());
    }
}
