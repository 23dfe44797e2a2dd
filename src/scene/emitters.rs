//! Emissive surfaces as lights: every triangle and sphere whose material has `emission`,
//! chosen in proportion to its power (`mean(emission) x area`) and sampled by area
//! (triangles) or by the solid angle it subtends (spheres). Only the front side emits: a
//! triangle toward its winding normal, a sphere outward.
//!
//! Because a primitive's selection probability is proportional to its area, the density of
//! a point on an emissive triangle is `mean(emission) / total_power` whatever the triangle:
//! a BSDF ray that hits one gets its light-sampling density for MIS from the hit alone
//! ([`Emitters::pdf_triangle_hit`]), with no per-primitive table.

use super::geometry::{Geometry, PrimRef};
use super::material::Material;
use crate::math::warp::{Distribution1D, sample_sphere_cone, sphere_cone_pdf, square_to_triangle};
use glam::Vec3;
use std::f32::consts::PI;

/// One emissive primitive.
#[derive(Clone, Copy, Debug, PartialEq)]
enum EmitterPrim {
    /// World-space vertices and unit front normal (the winding's).
    Triangle {
        p: [Vec3; 3],
        n: Vec3,
    },
    Sphere {
        center: Vec3,
        radius: f32,
    },
}

/// The scene's emissive primitives and the distribution that picks one.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Emitters {
    prims: Vec<EmitterPrim>,
    /// Each primitive's emitted radiance.
    radiance: Vec<Vec3>,
    pick: Distribution1D,
}

/// A point sampled on an emitter, seen from the shading point.
#[derive(Clone, Copy, Debug)]
pub struct EmitterSample {
    pub wi: Vec3,
    /// Distance to the sampled point.
    pub distance: f32,
    pub radiance: Vec3,
    /// Solid-angle density of `wi`, the primitive's selection included.
    pub pdf: f32,
}

/// The power weight of an emitter of radiance `le` and area `area`: what picks it.
#[inline]
fn power(le: Vec3, area: f32) -> f32 {
    (le.x + le.y + le.z) * (1.0 / 3.0) * area
}

impl Emitters {
    /// Collects the emissive primitives of `geometry` under `materials` (by slot).
    pub fn build(geometry: &Geometry, slot_material: &[u32], materials: &[Material]) -> Self {
        let emission_of = |slot: u32| {
            slot_material
                .get(slot as usize)
                .and_then(|&m| materials.get(m as usize))
                .map_or(Vec3::ZERO, |m| m.emission)
        };
        if !materials.iter().any(Material::is_emissive) {
            return Self::default();
        }
        let (mut prims, mut radiance, mut weights) = (Vec::new(), Vec::new(), Vec::new());
        for s in &geometry.spheres {
            let le = emission_of(s.slot);
            if le.max_element() > 0.0 {
                prims.push(EmitterPrim::Sphere {
                    center: s.center,
                    radius: s.radius,
                });
                radiance.push(le);
                weights.push(power(le, 4.0 * PI * s.radius * s.radius));
            }
        }
        for inst in &geometry.instances {
            for (local, &mtl) in inst.blas.tri_mtl.iter().enumerate() {
                let le = emission_of(inst.slot_base + mtl);
                if le.max_element() <= 0.0 {
                    continue;
                }
                let p = inst.world_triangle(local);
                let cross = (p[1] - p[0]).cross(p[2] - p[0]);
                let area = 0.5 * cross.length();
                if !(area > 0.0 && area.is_finite()) {
                    continue;
                }
                prims.push(EmitterPrim::Triangle {
                    p,
                    n: cross.normalize(),
                });
                radiance.push(le);
                weights.push(power(le, area));
            }
        }
        Self {
            prims,
            radiance,
            pick: Distribution1D::new(weights),
        }
    }

    /// Whether there is anything to sample.
    pub fn is_empty(&self) -> bool {
        !self.pick.is_sampleable()
    }

    /// The number of emissive primitives.
    pub fn len(&self) -> usize {
        self.prims.len()
    }

    /// A point on an emitter seen from `p`, chosen by power, from one 2D sample `u`.
    /// None when the point faces away from `p` or `p` is inside an emissive sphere.
    #[inline]
    pub fn sample(&self, p: Vec3, u: (f32, f32)) -> Option<EmitterSample> {
        // One 2D point does both: its first coordinate picks the emitter and, stretched over
        // the chosen bin, places the point on it (pbrt's remapping).
        let (k, prob, u0) = self.pick.sample(u.0)?;
        let u = (u0, u.1);
        let le = self.radiance[k];
        match self.prims[k] {
            EmitterPrim::Triangle { p: v, n } => {
                let (b0, b1) = square_to_triangle(u);
                let x = b0 * v[0] + b1 * v[1] + (1.0 - b0 - b1) * v[2];
                let to = x - p;
                let d2 = to.length_squared();
                if !(d2 > 0.0 && d2.is_finite()) {
                    return None;
                }
                let distance = d2.sqrt();
                let wi = to / distance;
                let cos_l = -wi.dot(n);
                if cos_l <= 0.0 {
                    return None;
                }
                Some(EmitterSample {
                    wi,
                    distance,
                    radiance: le,
                    pdf: self.area_density(le) * d2 / cos_l,
                })
            }
            EmitterPrim::Sphere { center, radius } => {
                let cone = sample_sphere_cone(p, center, radius, u)?;
                Some(EmitterSample {
                    wi: cone.wi,
                    distance: cone.distance,
                    radiance: le,
                    pdf: prob * cone.pdf(),
                })
            }
        }
    }

    /// The area density of a point on an emissive triangle of radiance `le`: its selection
    /// probability over its area, which is the same for every triangle (module docs).
    #[inline]
    fn area_density(&self, le: Vec3) -> f32 {
        (power(le, 1.0) as f64 / self.pick.sum()) as f32
    }

    /// The solid-angle density with which [`Self::sample`] from `from` picks the point `x`
    /// on an emissive triangle of radiance `le` and unit front normal `n`.
    #[inline]
    pub fn pdf_triangle_hit(&self, from: Vec3, x: Vec3, n: Vec3, le: Vec3) -> f32 {
        if self.is_empty() {
            return 0.0;
        }
        let to = x - from;
        let d2 = to.length_squared();
        let cos_l = (to.dot(n) / d2.sqrt()).abs();
        if cos_l <= 0.0 || !d2.is_finite() {
            return 0.0;
        }
        self.area_density(le) * d2 / cos_l
    }

    /// The solid-angle density with which [`Self::sample`] from `from` picks a direction
    /// toward the emissive sphere (`center`, `radius`) of radiance `le`.
    #[inline]
    pub fn pdf_sphere_hit(&self, from: Vec3, center: Vec3, radius: f32, le: Vec3) -> f32 {
        if self.is_empty() {
            return 0.0;
        }
        let prob = (power(le, 4.0 * PI * radius * radius) as f64 / self.pick.sum()) as f32;
        prob * sphere_cone_pdf(from, center, radius)
    }

    /// The emissive-sphere density for a hit on geometry sphere `prim` (a convenience over
    /// [`Self::pdf_sphere_hit`] for the integrator).
    pub fn pdf_hit(&self, geometry: &Geometry, prim: PrimRef, from: Vec3, x: Vec3, ng: Vec3, le: Vec3) -> f32 {
        match prim {
            PrimRef::Triangle(_) => self.pdf_triangle_hit(from, x, ng, le),
            PrimRef::Sphere(i) => {
                let s = &geometry.spheres[i as usize];
                self.pdf_sphere_hit(from, s.center, s.radius, le)
            }
        }
    }
}
