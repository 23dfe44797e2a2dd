//! The Whitted recursion: local shading from every light with hard shadows, plus mirror
//! reflection and a smooth dielectric, each branch traced to `max_depth` bounces.
//!
//! Surface response (issue 2's contract):
//! `(1 - r - t) * local + r * mirror + t * (F * reflected + (1 - F) * refracted)`,
//! with F the exact Fresnel reflectance (or 0 when `fresnel = false`, 1 under total internal
//! reflection). Refracted radiance is scaled by `1 / eta^2` (radiance compression across the
//! interface, as in pbrt and Mitsuba); through a closed object the factors cancel.

use super::optics::{fresnel_dielectric, reflect, refract};
use super::shading::brdf;
use super::stats::RayCounters;
use crate::math::Ray;
use crate::math::float::gamma;
use crate::math::float::offset_ray_origin;
use crate::math::sampling::PixelSampler;
use crate::scene::Scene;
use crate::scene::geometry::{Hit, PrimRef, SurfaceHit, TraversalCost};
use glam::Vec3;

/// The shortcuts the tracer takes because a scene does not need the work. Each is on by
/// default and can be switched off to prove it does not change the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Skips {
    /// No shadow ray toward a light behind the shading surface (it could only give zero).
    pub backfacing_shadow_rays: bool,
    /// No reflection / refraction rays for materials whose weights are zero.
    pub zero_weight_branches: bool,
    /// Branches whose throughput is below `min_contribution` are not traced.
    pub contribution_cutoff: bool,
}

impl Default for Skips {
    fn default() -> Self {
        Self {
            backfacing_shadow_rays: true,
            zero_weight_branches: true,
            contribution_cutoff: true,
        }
    }
}

impl Skips {
    pub const NONE: Skips = Skips {
        backfacing_shadow_rays: false,
        zero_weight_branches: false,
        contribution_cutoff: false,
    };
}

/// Shadow rays stop this fraction short of a point light, so a light resting on a surface is
/// not shadowed by that surface (pbrt's ShadowEpsilon).
const SHADOW_EPSILON: f32 = 1e-4;

/// Traces rays through one scene.
#[derive(Clone, Copy)]
pub struct Tracer<'a> {
    pub scene: &'a Scene,
    pub skips: Skips,
    /// The camera sample being traced; area lights take their sample points from it.
    pub sample: SampleKey,
}

/// Which camera sample a tracer works on: (seed, pixel) through the sampler, and the index.
/// Area lights use dimension pairs `2 + light + 16 * depth` of it (0: pixel, 1: lens), so
/// their points are stratified across a pixel's samples and the image stays deterministic.
#[derive(Clone, Copy, Debug)]
pub struct SampleKey {
    pub sampler: PixelSampler,
    pub index: u32,
}

impl Default for SampleKey {
    fn default() -> Self {
        Self {
            sampler: PixelSampler::new(0, 0, 0),
            index: 0,
        }
    }
}

impl<'a> Tracer<'a> {
    pub fn new(scene: &'a Scene) -> Self {
        Self {
            scene,
            skips: Skips::default(),
            sample: SampleKey::default(),
        }
    }

    /// Radiance along a camera ray.
    #[inline]
    pub fn radiance_primary(&self, ray: &Ray, c: &mut RayCounters) -> Vec3 {
        c.primary += 1;
        self.radiance(ray, 0, Vec3::ONE, c)
    }

    /// Radiance arriving at `ray.o` from direction `ray.d`, `depth` bounces after the primary
    /// hit, with `throughput` the weight this branch carries to the pixel.
    pub fn radiance(&self, ray: &Ray, depth: u32, throughput: Vec3, c: &mut RayCounters) -> Vec3 {
        let scene = self.scene;
        let mut cost = TraversalCost::default();
        let Some(hit) = scene.geometry.intersect(ray, f32::INFINITY, &mut cost) else {
            return scene.settings.background;
        };
        let si = scene.geometry.surface(ray, &hit, |o| scene.is_smooth(o));
        let m = scene.material_of(si.slot);
        let wo = -ray.d;
        // Two-sided surfaces: orient both normals toward the viewer.
        let front = wo.dot(si.ng) >= 0.0;
        let (ng, n) = if front { (si.ng, si.n) } else { (-si.ng, -si.n) };

        let mut l = Vec3::ZERO;
        let local_w = m.local_weight();
        if local_w > 0.0 || !self.skips.zero_weight_branches {
            let shadow_from = self.shadow_origin(&hit, &si, ng);
            l += local_w * self.direct(&si, shadow_from, m, n, ng, wo, depth, c);
        }
        if depth >= scene.settings.max_depth {
            return l;
        }
        let cutoff = if self.skips.contribution_cutoff {
            scene.settings.min_contribution
        } else {
            0.0
        };
        let worth = |w: f32| {
            let tp = throughput * w;
            (w > 0.0 || !self.skips.zero_weight_branches) && tp.max_element() >= cutoff
        };
        if worth(m.reflectivity) {
            let wr = self.reflected_dir(wo, n, ng, c);
            let child = self.spawn(&si, ng, wr);
            c.reflection += 1;
            l += m.reflectivity * self.radiance(&child, depth + 1, throughput * m.reflectivity, c);
        }
        if worth(m.transparency) {
            l += m.transparency * self.dielectric(&si, m, wo, n, ng, front, depth, throughput * m.transparency, c);
        }
        l
    }

    /// The smooth dielectric: Fresnel-weighted reflection plus refraction.
    #[allow(clippy::too_many_arguments)]
    fn dielectric(
        &self,
        si: &SurfaceHit,
        m: &crate::scene::Material,
        wo: Vec3,
        n: Vec3,
        ng: Vec3,
        entering: bool,
        depth: u32,
        throughput: Vec3,
        c: &mut RayCounters,
    ) -> Vec3 {
        let eta = if entering { m.ior } else { 1.0 / m.ior };
        let cos_i = n.dot(wo).max(0.0);
        let (wt, fixed) = transmitted_direction(wo, n, ng, eta);
        c.wrong_side_fixes += fixed as u64;
        let f = match wt {
            None => 1.0,
            Some(_) if m.fresnel => fresnel_dielectric(cos_i, eta),
            Some(_) => 0.0,
        };
        let cutoff = if self.skips.contribution_cutoff {
            self.scene.settings.min_contribution
        } else {
            0.0
        };
        let mut l = Vec3::ZERO;
        if (f > 0.0 || !self.skips.zero_weight_branches) && (throughput * f).max_element() >= cutoff {
            let wr = self.reflected_dir(wo, n, ng, c);
            c.reflection += 1;
            l += f * self.radiance(&self.spawn(si, ng, wr), depth + 1, throughput * f, c);
        }
        if let Some(wt) = wt {
            let kt = 1.0 - f;
            if (kt > 0.0 || !self.skips.zero_weight_branches) && (throughput * kt).max_element() >= cutoff {
                c.refraction += 1;
                let li = self.radiance(&self.spawn(si, ng, wt), depth + 1, throughput * kt, c);
                l += kt * li / (eta * eta);
            }
        }
        l
    }

    /// Mirror direction about the shading normal, bent to the geometric normal's mirror when
    /// the shading normal would send it below the surface.
    #[inline]
    fn reflected_dir(&self, wo: Vec3, n: Vec3, ng: Vec3, c: &mut RayCounters) -> Vec3 {
        let (wr, fixed) = reflected_direction(wo, n, ng);
        c.wrong_side_fixes += fixed as u64;
        wr
    }

    /// Where shadow rays leave a hit, with its error bound: the hit point itself, or with the
    /// shadow-terminator fix (Hanika, Ray Tracing Gems II ch. 4) on a smooth mesh, the point
    /// lifted onto the curved surface its vertex normals describe. A coarse smooth mesh shades
    /// with interpolated normals that face the light where the flat facet is already turned
    /// away, so shadow rays from the facet hit the neighbouring facets: a dark, faceted band
    /// at the terminator. Lighting is still evaluated at the true hit point.
    #[inline]
    fn shadow_origin(&self, hit: &Hit, si: &SurfaceHit, ng: Vec3) -> (Vec3, Vec3) {
        let scene = self.scene;
        let PrimRef::Triangle(i) = hit.prim else {
            return (si.p, si.p_error);
        };
        if !scene.terminator_fix(si.object) || !scene.is_smooth(si.object) {
            return (si.p, si.p_error);
        }
        let g = &scene.geometry;
        let (v, vn) = (g.tri_p[i as usize], g.tri_n[i as usize]);
        let b = [1.0 - hit.b1 - hit.b2, hit.b1, hit.b2];
        let mut lift = Vec3::ZERO;
        for k in 0..3 {
            // Vertex normals on the side being shaded (ng is already oriented toward wo).
            let nk = if vn[k].dot(ng) < 0.0 { -vn[k] } else { vn[k] };
            // Project p onto vertex k's tangent plane when p lies below it.
            let below = (si.p - v[k]).dot(nk).min(0.0);
            lift -= b[k] * below * nk;
        }
        let p = si.p + lift;
        if !p.is_finite() {
            return (si.p, si.p_error);
        }
        (p, si.p_error + gamma(6) * (p.abs() + lift.abs()))
    }

    /// A secondary ray leaving the surface toward `w`, its origin offset by the hit point's
    /// error bound to the side `w` goes.
    #[inline]
    fn spawn(&self, si: &SurfaceHit, ng: Vec3, w: Vec3) -> Ray {
        Ray::new(offset_ray_origin(si.p, si.p_error, ng, w), w)
    }

    /// Local shading: every light, with an any-hit shadow ray each.
    #[allow(clippy::too_many_arguments)]
    fn direct(
        &self,
        si: &SurfaceHit,
        shadow_from: (Vec3, Vec3),
        m: &crate::scene::Material,
        n: Vec3,
        ng: Vec3,
        wo: Vec3,
        depth: u32,
        c: &mut RayCounters,
    ) -> Vec3 {
        let mut l = Vec3::ZERO;
        for (li, light) in self.scene.lights.iter().enumerate() {
            let u = if light.is_area() {
                let key = &self.sample;
                key.sampler.dimension_2d(key.index, 2 + li as u32 + 16 * depth)
            } else {
                (0.5, 0.5)
            };
            let Some(ls) = light.sample(si.p, u) else { continue };
            let cos = n.dot(ls.wi);
            if cos <= 0.0 && self.skips.backfacing_shadow_rays {
                continue;
            }
            let o = offset_ray_origin(shadow_from.0, shadow_from.1, ng, ls.wi);
            let (d, t_max) = if ls.distance.is_finite() {
                let to = si.p + ls.wi * ls.distance - o;
                let len = to.length();
                (to / len, len * (1.0 - SHADOW_EPSILON))
            } else {
                (ls.wi, f32::INFINITY)
            };
            c.shadow += 1;
            if cos <= 0.0 || self.scene.geometry.occluded(&Ray::new(o, d), t_max) {
                continue;
            }
            l += brdf(m, n, wo, ls.wi) * ls.irradiance * cos;
        }
        l
    }
}

/// The mirror direction of `wo` about the shading normal `n`, and whether it had to be bent:
/// when `n` would send it below the geometric surface (`ng`, oriented toward `wo`), the
/// mirror direction about `ng` is used instead (or `ng` itself when even that is not above).
#[inline]
pub fn reflected_direction(wo: Vec3, n: Vec3, ng: Vec3) -> (Vec3, bool) {
    let wr = reflect(wo, n);
    if wr.dot(ng) > 0.0 {
        return (wr.normalize(), false);
    }
    let wg = reflect(wo, ng);
    (if wg.dot(ng) > 0.0 { wg.normalize() } else { ng }, true)
}

/// The refracted direction through the shading normal `n` (None under total internal
/// reflection), and whether it had to be bent: smooth normals can send the transmitted ray
/// back out of the geometric surface, in which case it is refracted about `ng`, which cannot.
#[inline]
pub fn transmitted_direction(wo: Vec3, n: Vec3, ng: Vec3, eta: f32) -> (Option<Vec3>, bool) {
    match refract(wo, n, eta) {
        Some(t) if t.dot(ng) >= 0.0 => (refract(wo, ng, eta).filter(|t| t.dot(ng) < 0.0), true),
        wt => (wt, false),
    }
}
