//! Floating-point error helpers in the style of pbrt-v4 (section 6.8): `gamma(n)` bounds and
//! one-ulp steps, used to offset secondary ray origins by a bound on the hit point's error.

use glam::Vec3;

/// Machine epsilon for f32 rounding: half an ulp of 1.0.
pub const MACHINE_EPSILON: f32 = f32::EPSILON * 0.5;

/// pbrt's gamma(n) = n*eps / (1 - n*eps), the bound on the relative error of n rounded ops.
#[inline]
pub fn gamma(n: i32) -> f32 {
    let ne = n as f32 * MACHINE_EPSILON;
    ne / (1.0 - ne)
}

/// The next representable f32 above `v` (+0 for -0; infinities and NaN unchanged).
#[inline]
pub fn next_float_up(v: f32) -> f32 {
    if v.is_infinite() && v > 0.0 || v.is_nan() {
        return v;
    }
    let v = if v == -0.0 { 0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v >= 0.0 { bits + 1 } else { bits - 1 };
    f32::from_bits(bits)
}

/// The next representable f32 below `v`.
#[inline]
pub fn next_float_down(v: f32) -> f32 {
    if v.is_infinite() && v < 0.0 || v.is_nan() {
        return v;
    }
    let v = if v == 0.0 { -0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v > 0.0 { bits - 1 } else { bits + 1 };
    f32::from_bits(bits)
}

/// Offsets a ray origin leaving point `p` (absolute error bound `p_error` per axis) along the
/// geometric normal `ng`, to the side `w` points to, far enough that the new ray cannot
/// re-intersect the surface it leaves (pbrt-v4 `OffsetRayOrigin`). Scale-aware: the offset
/// grows with the magnitude of `p`, so no fixed epsilon is needed at any scene scale.
#[inline(always)]
pub fn offset_ray_origin(p: Vec3, p_error: Vec3, ng: Vec3, w: Vec3) -> Vec3 {
    let d = ng.abs().dot(p_error);
    let mut offset = d * ng;
    if w.dot(ng) < 0.0 {
        offset = -offset;
    }
    let mut po = p + offset;
    // Round away from p so the offset survives the addition's own rounding.
    for i in 0..3 {
        if offset[i] > 0.0 {
            po[i] = next_float_up(po[i]);
        } else if offset[i] < 0.0 {
            po[i] = next_float_down(po[i]);
        }
    }
    po
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_float_steps_one_ulp() {
        assert!(next_float_up(1.0) > 1.0);
        assert_eq!(next_float_down(next_float_up(1.0)), 1.0);
        assert_eq!(next_float_up(-0.0), f32::from_bits(1));
        assert!(next_float_down(0.0) < 0.0);
    }

    #[test]
    fn offset_leaves_the_side_of_w() {
        let p = Vec3::new(1e5, 3.0, -2e4);
        let err = Vec3::splat(gamma(7)) * p.abs();
        let n = Vec3::Y;
        let up = offset_ray_origin(p, err, n, Vec3::new(0.3, 1.0, 0.0));
        let down = offset_ray_origin(p, err, n, Vec3::new(0.3, -1.0, 0.0));
        assert!(up.y > p.y && down.y < p.y);
    }
}
