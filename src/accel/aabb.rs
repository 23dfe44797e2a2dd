//! Axis-aligned bounding boxes and the slab test.

use glam::Vec3;

/// An axis-aligned box; `EMPTY` has min > max so any union with it is the other operand.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Default for Aabb {
    fn default() -> Self {
        Aabb::EMPTY
    }
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    pub fn from_point(p: Vec3) -> Self {
        Self { min: p, max: p }
    }

    pub fn union(self, o: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    pub fn grow(self, p: Vec3) -> Aabb {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }

    pub fn centroid(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    pub fn extent(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            self.max - self.min
        }
    }

    /// Half the surface area (the SAH only needs ratios).
    pub fn half_area(&self) -> f32 {
        let e = self.extent();
        e.x * e.y + e.y * e.z + e.z * e.x
    }
}

/// Per-ray constants for slab tests.
#[derive(Clone, Copy, Debug)]
pub struct RayBoxPrecomp {
    pub o: Vec3,
    pub inv_d: Vec3,
}

impl RayBoxPrecomp {
    pub fn new(o: Vec3, d: Vec3) -> Self {
        // A zero direction component would give 0 * inf = NaN in the slab test; a tiny
        // stand-in keeps the arithmetic finite with the same sign behaviour.
        let safe = |c: f32| {
            if c.abs() < 1e-30 {
                if c.is_sign_negative() { -1e-30 } else { 1e-30 }
            } else {
                c
            }
        };
        Self {
            o,
            inv_d: Vec3::new(1.0 / safe(d.x), 1.0 / safe(d.y), 1.0 / safe(d.z)),
        }
    }
}

/// Conservative slab-test widening (pbrt-v4 section 6.8.2): the far distance is enlarged by
/// 2 gamma(3) so rounding can never reject a box the ray truly touches (watertightness).
pub const SLAB_WIDEN: f32 = 1.0 + 2.0 * 3.0 * (f32::EPSILON * 0.5) / (1.0 - 3.0 * (f32::EPSILON * 0.5));

/// Entry distance of the ray into the box within [0, t_max], or infinity when it misses.
#[inline(always)]
pub fn slab_entry(bmin: Vec3, bmax: Vec3, r: &RayBoxPrecomp, t_max: f32) -> f32 {
    let t1 = (bmin - r.o) * r.inv_d;
    let t2 = (bmax - r.o) * r.inv_d;
    let tnear = t1.min(t2).max_element().max(0.0);
    let tfar = t1.max(t2).min_element() * SLAB_WIDEN;
    if tnear <= tfar && tnear <= t_max {
        tnear
    } else {
        f32::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::float::gamma;

    #[test]
    fn widen_matches_gamma() {
        assert!((SLAB_WIDEN - (1.0 + 2.0 * gamma(3))).abs() < 1e-12);
    }

    #[test]
    fn slab_hits_and_misses() {
        let b = Aabb {
            min: Vec3::splat(-1.0),
            max: Vec3::splat(1.0),
        };
        let r = RayBoxPrecomp::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z);
        assert_eq!(slab_entry(b.min, b.max, &r, 100.0), 4.0);
        assert!(slab_entry(b.min, b.max, &r, 3.0).is_infinite());
        let r = RayBoxPrecomp::new(Vec3::new(0.0, 2.0, -5.0), Vec3::Z);
        assert!(slab_entry(b.min, b.max, &r, 100.0).is_infinite());
        // A flat box (a planar triangle's bounds) is still hit.
        let flat = Aabb {
            min: Vec3::new(-1.0, 0.0, -1.0),
            max: Vec3::new(1.0, 0.0, 1.0),
        };
        let r = RayBoxPrecomp::new(Vec3::new(0.2, 3.0, 0.1), -Vec3::Y);
        assert_eq!(slab_entry(flat.min, flat.max, &r, 100.0), 3.0);
    }
}
