//! Emissive surfaces as lights: every triangle and sphere whose material has `emission`,
//! chosen in proportion to its power (`mean(emission) x area`) and sampled by area
//! (triangles) or by the solid angle it subtends (spheres). Only the front side emits: a
//! triangle toward its winding normal, a sphere outward.
//!
//! Because a primitive's selection probability is proportional to its area, the density of
//! a point on an emissive triangle is `mean(emission) / total_power` whatever the triangle:
//! a BSDF ray that hits one gets its light-sampling density for MIS from the hit alone
//! ([`Emitters::pdf_triangle_hit`]), with no per-primitive table.
//!
//! An emission texture varies the radiance over a primitive: the primitive is still picked by
//! its material's mean emission, and the sampled point reads the texture (so the estimate is
//! the texture's, only its variance depends on the choice). An alpha-tested cut-out emits
//! nothing where it is cut away: a sample there carries nothing.

use super::geometry::{Geometry, PrimRef, sphere_uv};
use super::material::{Cutout, Material};
use super::texture::TextureMap;
use crate::math::warp::{Distribution1D, sample_sphere_cone, sphere_cone_pdf, square_to_triangle};
use glam::{Mat3, Vec2, Vec3};
use std::f32::consts::PI;

/// One emissive primitive.
#[derive(Clone, Copy, Debug, PartialEq)]
enum EmitterPrim {
    /// World-space vertices and unit front normal (the winding's).
    Triangle {
        p: [Vec3; 3],
        n: Vec3,
        /// Texture coordinates at the corners (read only with a `look`; NaN: none).
        uv: [Vec2; 3],
        look: u32,
        /// The area density of a point sampled on it, its selection included
        /// ([`Emitters::area_density`] of its radiance), kept so a sample divides by nothing.
        density: f32,
    },
    Sphere {
        center: Vec3,
        radius: f32,
        /// The object's inverse linear transform, for texture coordinates.
        frame: Mat3,
        look: u32,
    },
}

/// A primitive whose radiance is its material's constant emission.
const CONSTANT: u32 = u32::MAX;

/// What varies over an emissive material's surface.
#[derive(Clone, Debug, PartialEq)]
struct Look {
    emission_map: Option<TextureMap>,
    cutout: Option<Cutout>,
}

/// The scene's emissive primitives and the distribution that picks one.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Emitters {
    prims: Vec<EmitterPrim>,
    /// Each primitive's emitted radiance (its material's mean, for a textured one).
    radiance: Vec<Vec3>,
    /// The varying materials the primitives' `look` indices name.
    looks: Vec<Look>,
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
        // One look per material that varies, in material order.
        let mut looks = Vec::new();
        let look_of: Vec<u32> = materials
            .iter()
            .map(|m| {
                if m.emission_map.is_none() && m.cutout.is_none() {
                    return CONSTANT;
                }
                looks.push(Look {
                    emission_map: m.emission_map.clone(),
                    cutout: m.cutout.clone(),
                });
                (looks.len() - 1) as u32
            })
            .collect();
        let look = |slot: u32| {
            slot_material
                .get(slot as usize)
                .and_then(|&m| look_of.get(m as usize).copied())
                .unwrap_or(CONSTANT)
        };
        let (mut prims, mut radiance, mut weights) = (Vec::new(), Vec::new(), Vec::new());
        for (i, s) in geometry.spheres.iter().enumerate() {
            let le = emission_of(s.slot);
            if le.max_element() > 0.0 {
                prims.push(EmitterPrim::Sphere {
                    center: s.center,
                    radius: s.radius,
                    frame: geometry
                        .sphere_object_from_world
                        .get(i)
                        .copied()
                        .unwrap_or(Mat3::IDENTITY),
                    look: look(s.slot),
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
                    uv: inst.blas.tri_uv.get(local).copied().unwrap_or([Vec2::NAN; 3]),
                    look: look(inst.slot_base + mtl),
                    density: 0.0,
                });
                radiance.push(le);
                weights.push(power(le, area));
            }
        }
        let mut emitters = Self {
            prims,
            radiance,
            looks,
            pick: Distribution1D::new(weights),
        };
        for k in 0..emitters.prims.len() {
            let d = emitters.area_density(emitters.radiance[k]);
            if let EmitterPrim::Triangle { density, .. } = &mut emitters.prims[k] {
                *density = d;
            }
        }
        emitters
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
            EmitterPrim::Triangle {
                p: v,
                n,
                uv,
                look,
                density,
            } => {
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
                let radiance = if look == CONSTANT {
                    le
                } else {
                    let at = b0 * uv[0] + b1 * uv[1] + (1.0 - b0 - b1) * uv[2];
                    self.radiance_at(look, at.is_finite().then_some(at), le)?
                };
                Some(EmitterSample {
                    wi,
                    distance,
                    radiance,
                    pdf: density * d2 / cos_l,
                })
            }
            EmitterPrim::Sphere {
                center,
                radius,
                frame,
                look,
            } => {
                let cone = sample_sphere_cone(p, center, radius, u)?;
                let radiance = if look == CONSTANT {
                    le
                } else {
                    let normal = (p + cone.wi * cone.distance - center).normalize_or_zero();
                    self.radiance_at(look, Some(sphere_uv((frame * normal).normalize_or_zero())), le)?
                };
                Some(EmitterSample {
                    wi: cone.wi,
                    distance: cone.distance,
                    radiance,
                    pdf: prob * cone.pdf(),
                })
            }
        }
    }

    /// The radiance of a varying primitive at texture coordinates `uv`; None where its
    /// cut-out removes the surface.
    #[inline]
    fn radiance_at(&self, look: u32, uv: Option<Vec2>, le: Vec3) -> Option<Vec3> {
        let l = &self.looks[look as usize];
        if l.cutout.as_ref().is_some_and(|c| !c.keeps(uv)) {
            return None;
        }
        Some(match (&l.emission_map, uv) {
            (Some(map), Some(uv)) => map.sample(uv),
            _ => le,
        })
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
