//! The path integrator (`[render] integrator = "path"`): unidirectional path tracing with
//! next-event estimation toward every light and multiple importance sampling (power
//! heuristic) against BSDF sampling, as pbrt-v4's `PathIntegrator` and Mitsuba 3's `path`.
//!
//! At each vertex the integrator adds the emission it found (weighted against the light
//! sampling that could have found it), then, while the path has bounces left, samples every
//! `[[lights]]` entry once, one emissive primitive (chosen by power) and the environment,
//! and continues along a BSDF sample. `max_depth` counts bounces after the primary hit
//! (0 = direct light only), so a path has at most `max_depth + 2` segments: Mitsuba's
//! `max_depth` is Glint's + 2. From bounce `rr_depth` on, Russian roulette continues a path
//! with probability `min(0.95, max(throughput) * eta^2)` and divides by it (unbiased).
//!
//! Sphere and quad lights are visible emitters here (camera and BSDF rays see them, and
//! they block other lights' shadow rays); emissive materials emit from their front side
//! only. Without an `[environment]`, `render.background` is seen by camera rays and perfect
//! specular chains and lights nothing.
//!
//! Random numbers: vertex `k` uses dimension pairs `2 + 32 k + slot` of the camera sample
//! ([`SampleKey`](super::integrator::SampleKey)), so images are deterministic for any thread
//! count.

use super::bsdf::Bsdf;
use super::integrator::{SHADOW_EPSILON, ShadowOrigin, Tracer};
use super::stats::RayCounters;
use crate::math::Ray;
use crate::math::float::offset_ray_origin;
use crate::math::warp::power_heuristic;
use crate::scene::geometry::{Hit, NO_INSTANCE, PrimRef, SurfaceHit, TraversalCost};
use crate::scene_desc::Integrator;
use glam::Vec3;

/// Dimension pairs each path vertex may use.
const DIMS_PER_VERTEX: u32 = 32;
/// Slots within a vertex's dimension pairs.
const SLOT_BSDF: u32 = 0;
const SLOT_LOBE_AND_ROULETTE: u32 = 1;
const SLOT_EMITTER_POINT: u32 = 2;
const SLOT_EMITTER_PICK: u32 = 3;
const SLOT_ENVIRONMENT: u32 = 4;
const SLOT_FIRST_LIGHT: u32 = 5;

/// What the previous vertex's BSDF sample says about the next hit, for MIS.
#[derive(Clone, Copy, Debug)]
struct Previous {
    /// Where the ray left from.
    p: Vec3,
    /// The BSDF sample's solid-angle density; meaningless when `delta`.
    pdf: f32,
    /// The camera or a delta lobe: nothing else could have found what the ray hits.
    delta: bool,
}

impl Previous {
    /// The MIS weight of what this ray found against light sampling of density `light_pdf`.
    #[inline]
    fn weight(&self, light_pdf: f32) -> f32 {
        if self.delta {
            1.0
        } else {
            power_heuristic(self.pdf, light_pdf)
        }
    }
}

impl Tracer<'_> {
    /// The 2D sample point for `slot` of path vertex `vertex`.
    #[inline]
    fn path_sample(&self, vertex: u32, slot: u32) -> (f32, f32) {
        let key = &self.sample;
        key.sampler
            .dimension_2d(key.index, 2 + DIMS_PER_VERTEX * vertex + slot.min(DIMS_PER_VERTEX - 1))
    }

    /// Radiance along a camera ray, by path tracing.
    pub fn radiance_path(&self, camera_ray: &Ray, c: &mut RayCounters) -> Vec3 {
        let scene = self.scene;
        let settings = &scene.settings;
        c.primary += 1;
        let (mut l, mut beta) = (Vec3::ZERO, Vec3::ONE);
        // The product of eta^2 over refractions: roulette looks at the throughput a path
        // would have in the medium it started in (pbrt's etaScale).
        let mut eta_scale = 1.0f32;
        let mut ray = *camera_ray;
        let mut skip = NO_INSTANCE;
        let mut prev = Previous {
            p: ray.o,
            pdf: 0.0,
            delta: true,
        };
        for vertex in 0u32.. {
            let mut cost = TraversalCost::default();
            let hit = scene.geometry.intersect_skipping(&ray, f32::INFINITY, &mut cost, skip);
            let t_hit = hit.map_or(f32::INFINITY, |h| h.t);
            if let Some((li, lh)) = self.closest_light_shape(&ray, t_hit) {
                let w = prev.weight(scene.lights[li].pdf(prev.p, ray.d, lh.t));
                l += beta * lh.radiance * w;
                break;
            }
            let Some(hit) = hit else {
                l += beta * self.escaped(&ray, &prev);
                break;
            };
            let si = scene.geometry.surface_with(
                &ray,
                &hit,
                |o| scene.is_smooth(o),
                |slot| scene.material_of(slot).albedo_map.is_some(),
            );
            let m = scene.material_of(si.slot);
            let wo = -ray.d;
            let outside = wo.dot(si.ng) >= 0.0;
            let (ng, n) = if outside { (si.ng, si.n) } else { (-si.ng, -si.n) };
            if m.is_emissive()
                && let Some(front) = self.emitting_normal(&hit, &si)
                && wo.dot(front) > 0.0
            {
                let light_pdf = if prev.delta {
                    0.0
                } else {
                    scene
                        .emitters
                        .pdf_hit(&scene.geometry, hit.prim, prev.p, si.p, front, m.emission)
                };
                l += beta * m.emission * prev.weight(light_pdf);
            }
            if vertex > settings.max_depth {
                break;
            }
            let bsdf = Bsdf::new(m, m.albedo_at(si.uv), n, ng, outside);
            if bsdf.has_smooth_lobe() {
                let from = self.shadow_origin(&hit, &si, ng);
                l += beta * self.direct_light(&bsdf, &hit, &si, &from, ng, wo, vertex, c);
            }
            let (u_lobe, u_rr) = self.path_sample(vertex, SLOT_LOBE_AND_ROULETTE);
            let Some(bs) = bsdf.sample(wo, u_lobe, self.path_sample(vertex, SLOT_BSDF)) else {
                break;
            };
            beta *= bs.weight;
            if !(beta.max_element() > 0.0) || !beta.is_finite() {
                break;
            }
            eta_scale *= bs.eta * bs.eta;
            prev = Previous {
                p: si.p,
                pdf: bs.pdf,
                delta: bs.delta,
            };
            (ray, skip) = self.spawn(&hit, &si, ng, bs.wi);
            c.bounce += 1;
            // Bounce `vertex + 1` has been sampled.
            if vertex + 1 >= settings.rr_depth {
                let q = (beta.max_element() * eta_scale).min(0.95);
                if u_rr >= q {
                    break;
                }
                beta /= q;
            }
        }
        l
    }

    /// What a ray that leaves the scene sees: the environment, weighted against its light
    /// sampling, or the background along camera and specular paths only.
    #[inline]
    fn escaped(&self, ray: &Ray, prev: &Previous) -> Vec3 {
        match &self.scene.environment {
            Some(env) => {
                let le = env.eval(ray.d);
                let light_pdf = if prev.delta || !env.is_sampleable() {
                    0.0
                } else {
                    env.pdf(ray.d)
                };
                le * prev.weight(light_pdf)
            }
            None if prev.delta => self.scene.settings.background,
            None => Vec3::ZERO,
        }
    }

    /// The side an emissive hit emits toward: the sphere's outward normal, or the
    /// triangle's winding normal in world space (what the emitter sampler uses).
    #[inline]
    pub(super) fn emitting_normal(&self, hit: &Hit, si: &SurfaceHit) -> Option<Vec3> {
        match hit.prim {
            PrimRef::Sphere(_) => Some(si.ng),
            PrimRef::Triangle(i) => {
                let p = self.scene.geometry.world_triangle(i);
                let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
                (n != Vec3::ZERO).then_some(n)
            }
        }
    }

    /// The nearest sphere or quad light `ray` meets before `t_max`.
    #[inline]
    fn closest_light_shape(&self, ray: &Ray, t_max: f32) -> Option<(usize, crate::scene::light::LightHit)> {
        let mut best: Option<(usize, crate::scene::light::LightHit)> = None;
        for (li, light) in self.scene.lights.iter().enumerate() {
            let limit = best.map_or(t_max, |(_, h)| h.t);
            if let Some(h) = light.intersect(ray.o, ray.d, limit) {
                best = Some((li, h));
            }
        }
        best
    }

    /// Next-event estimation at a vertex: every light, one emissive primitive and the
    /// environment, each through a shadow ray, weighted against BSDF sampling.
    #[allow(clippy::too_many_arguments)]
    fn direct_light(
        &self,
        bsdf: &Bsdf,
        hit: &Hit,
        si: &SurfaceHit,
        from: &ShadowOrigin,
        ng: Vec3,
        wo: Vec3,
        vertex: u32,
        c: &mut RayCounters,
    ) -> Vec3 {
        let scene = self.scene;
        let mut l = Vec3::ZERO;
        for (li, light) in scene.lights.iter().enumerate() {
            let u = if light.is_area() {
                self.path_sample(vertex, SLOT_FIRST_LIGHT + li as u32)
            } else {
                (0.5, 0.5)
            };
            let Some(ls) = light.sample(si.p, u) else { continue };
            let (f, bsdf_pdf) = bsdf.eval(wo, ls.wi);
            if f.max_element() <= 0.0 {
                continue;
            }
            if self.unoccluded(hit, si, from, ng, ls.wi, ls.distance, Some(li), c) {
                l += f * ls.irradiance * power_heuristic(ls.pdf, bsdf_pdf);
            }
        }
        if !scene.emitters.is_empty() {
            let (u_pick, _) = self.path_sample(vertex, SLOT_EMITTER_PICK);
            if let Some(es) = scene
                .emitters
                .sample(si.p, u_pick, self.path_sample(vertex, SLOT_EMITTER_POINT))
            {
                let (f, bsdf_pdf) = bsdf.eval(wo, es.wi);
                if f.max_element() > 0.0 && self.unoccluded(hit, si, from, ng, es.wi, es.distance, None, c) {
                    l += f * es.radiance * (power_heuristic(es.pdf, bsdf_pdf) / es.pdf);
                }
            }
        }
        if let Some(env) = scene.environment.as_deref().filter(|e| e.is_sampleable())
            && let Some(es) = env.sample(self.path_sample(vertex, SLOT_ENVIRONMENT))
        {
            let (f, bsdf_pdf) = bsdf.eval(wo, es.wi);
            if f.max_element() > 0.0
                && es.pdf > 0.0
                && self.unoccluded(hit, si, from, ng, es.wi, f32::INFINITY, None, c)
            {
                l += f * es.radiance * (power_heuristic(es.pdf, bsdf_pdf) / es.pdf);
            }
        }
        l
    }

    /// Whether the shadow ray from the hit toward `wi` clears `distance` (infinite: the
    /// environment or a directional light): no geometry and, in path mode (where area
    /// lights are surfaces), no area light but `light`.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub(super) fn unoccluded(
        &self,
        hit: &Hit,
        si: &SurfaceHit,
        from: &ShadowOrigin,
        ng: Vec3,
        wi: Vec3,
        distance: f32,
        light: Option<usize>,
        c: &mut RayCounters,
    ) -> bool {
        let o = offset_ray_origin(from.p, from.p_error, ng, wi);
        let (d, t_max) = if distance.is_finite() {
            let to = si.p + wi * distance - o;
            let len = to.length();
            (to / len, len * (1.0 - SHADOW_EPSILON))
        } else {
            (wi, f32::INFINITY)
        };
        if !d.is_finite() {
            return false;
        }
        c.shadow += 1;
        let ray = Ray::new(o, d);
        let skip = if from.on_surface {
            self.left_behind(hit, ng, wi, d)
        } else {
            NO_INSTANCE
        };
        if self.scene.geometry.occluded_skipping(&ray, t_max, skip) {
            return false;
        }
        self.scene.settings.integrator != Integrator::Path
            || !self
                .scene
                .lights
                .iter()
                .enumerate()
                .any(|(k, other)| Some(k) != light && other.intersect(ray.o, ray.d, t_max).is_some())
    }
}
