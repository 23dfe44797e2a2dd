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
//! ([`PixelSample`](crate::math::sampling::PixelSample)), so images are deterministic for
//! any thread count.

use super::bsdf::Bsdf;
use super::integrator::{
    Branch, EMITTER_LIGHT, ENVIRONMENT_LIGHT, NoRecorder, NoteKind, RayRecorder, SHADOW_EPSILON, ShadowOrigin,
    ShadowRecord, Tracer,
};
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
const SLOT_EMITTER: u32 = 2;
const SLOT_ENVIRONMENT: u32 = 3;
const SLOT_FIRST_LIGHT: u32 = 4;

/// A path vertex as next-event estimation sees it.
struct Vertex<'a> {
    si: &'a SurfaceHit,
    from: &'a ShadowOrigin,
    /// The geometric normal on the side the path arrived from.
    ng: Vec3,
    wo: Vec3,
    index: u32,
}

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
        self.sample
            .dimension_2d(2 + DIMS_PER_VERTEX * vertex + slot.min(DIMS_PER_VERTEX - 1))
    }

    /// Radiance along a camera ray, by path tracing.
    pub fn radiance_path(&self, camera_ray: &Ray, c: &mut RayCounters) -> Vec3 {
        self.radiance_path_rec(camera_ray, c, &mut NoRecorder)
    }

    /// [`Self::radiance_path`], reporting the path to `rec` (the ray-tree inspector): a chain
    /// of segments, each node's throughput the path's, its shadow rays and emission already
    /// weighted by it, and its radiance what the path adds to the pixel from that segment on.
    pub fn radiance_path_rec<R: RayRecorder>(&self, camera_ray: &Ray, c: &mut RayCounters, rec: &mut R) -> Vec3 {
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
        // What the pixel had when each recorded segment began.
        let mut open: Vec<Vec3> = Vec::new();
        if R::ACTIVE {
            rec.begin(Branch::Primary, &ray, 0, beta, 1.0);
            open.push(l);
        }
        for vertex in 0u32.. {
            let mut cost = TraversalCost::default();
            let hit = scene.intersect_skipping(&ray, f32::INFINITY, &mut cost, skip);
            let t_hit = hit.map_or(f32::INFINITY, |h| h.t);
            if let Some((li, lh)) = self.closest_light_shape(&ray, t_hit) {
                let w = prev.weight(scene.lights[li].pdf(prev.p, ray.d, lh.t));
                let e = beta * lh.radiance * w;
                l += e;
                if R::ACTIVE {
                    rec.emission(e);
                }
                break;
            }
            let Some(hit) = hit else {
                let e = beta * self.escaped(&ray, &prev);
                l += e;
                if R::ACTIVE {
                    rec.emission(e);
                }
                break;
            };
            let si = scene.geometry.surface_with(
                &ray,
                &hit,
                |o| scene.is_smooth(o),
                |slot| scene.material_of(slot).reads_uv(),
            );
            let m = scene.material_of(si.slot);
            let wo = -ray.d;
            let outside = wo.dot(si.ng) >= 0.0;
            let (ng, n) = if outside { (si.ng, si.n) } else { (-si.ng, -si.n) };
            if R::ACTIVE {
                rec.hit(&hit, &si, m, n, ng, outside);
            }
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
                let e = beta * m.emission_at(si.uv) * prev.weight(light_pdf);
                l += e;
                if R::ACTIVE {
                    rec.emission(e);
                }
            }
            if vertex > settings.max_depth {
                if R::ACTIVE {
                    rec.note(NoteKind::MaxDepth {
                        max_depth: settings.max_depth,
                    });
                }
                break;
            }
            let surface = m.surface_at(si.uv, si.color);
            let bsdf = Bsdf::new(m, &surface, n, ng, outside);
            if bsdf.has_smooth_lobe() {
                let from = self.shadow_origin(&hit, &si, ng);
                let at = Vertex {
                    si: &si,
                    from: &from,
                    ng,
                    wo,
                    index: vertex,
                };
                l += beta * self.direct_light(&bsdf, &at, beta, c, rec);
            }
            // Only a BSDF with a choice to make reads u_lobe, and only roulette reads u_rr.
            let roulette = vertex + 1 >= settings.rr_depth;
            let (u_lobe, u_rr) = if roulette || bsdf.chooses() {
                self.path_sample(vertex, SLOT_LOBE_AND_ROULETTE)
            } else {
                (0.0, 0.0)
            };
            let Some(bs) = bsdf.sample(wo, u_lobe, self.path_sample(vertex, SLOT_BSDF)) else {
                break;
            };
            beta *= bs.weight;
            if !beta.is_finite() || beta.max_element() <= 0.0 {
                break;
            }
            eta_scale *= bs.eta * bs.eta;
            prev = Previous {
                p: si.p,
                pdf: bs.pdf,
                delta: bs.delta,
            };
            (ray, skip) = self.spawn(&si, ng, bs.wi);
            // Bounce `vertex + 1` has been sampled.
            if roulette {
                let q = (beta.max_element() * eta_scale).min(0.95);
                if u_rr >= q {
                    if R::ACTIVE {
                        rec.note(NoteKind::Roulette {
                            bounce: vertex + 1,
                            probability: q,
                        });
                    }
                    break;
                }
                beta /= q;
            }
            c.bounce += 1;
            if R::ACTIVE {
                rec.begin(Branch::Bounce, &ray, vertex + 1, beta, 1.0);
                open.push(l);
            }
        }
        while let Some(before) = open.pop() {
            rec.end(l - before);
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
    /// environment, each through a shadow ray, weighted against BSDF sampling. `beta` (the
    /// path's throughput) only scales what `rec` is told.
    fn direct_light<R: RayRecorder>(
        &self,
        bsdf: &Bsdf,
        at: &Vertex,
        beta: Vec3,
        c: &mut RayCounters,
        rec: &mut R,
    ) -> Vec3 {
        let scene = self.scene;
        let mut l = Vec3::ZERO;
        for (li, light) in scene.lights.iter().enumerate() {
            let u = if light.is_area() {
                self.path_sample(at.index, SLOT_FIRST_LIGHT + li as u32)
            } else {
                (0.5, 0.5)
            };
            let Some(ls) = light.sample(at.si.p, u) else { continue };
            let (f, bsdf_pdf) = bsdf.eval(at.wo, ls.wi);
            if f.max_element() <= 0.0 {
                continue;
            }
            let visible = self.unoccluded(at.si, at.from, at.ng, ls.wi, ls.distance, Some(li), c);
            let e = f * ls.irradiance * power_heuristic(ls.pdf, bsdf_pdf);
            if visible {
                l += e;
            }
            if R::ACTIVE {
                let point = ls.distance.is_finite().then(|| at.si.p + ls.wi * ls.distance);
                self.record_shadow(rec, at, li, ls.wi, ls.distance, point, ls.irradiance, visible, beta * e);
            }
        }
        if !scene.emitters.is_empty()
            && let Some(es) = scene.emitters.sample(at.si.p, self.path_sample(at.index, SLOT_EMITTER))
        {
            let (f, bsdf_pdf) = bsdf.eval(at.wo, es.wi);
            if f.max_element() > 0.0 {
                let visible = self.unoccluded(at.si, at.from, at.ng, es.wi, es.distance, None, c);
                let e = f * es.radiance * (power_heuristic(es.pdf, bsdf_pdf) / es.pdf);
                if visible {
                    l += e;
                }
                if R::ACTIVE {
                    let point = Some(at.si.p + es.wi * es.distance);
                    let irradiance = es.radiance / es.pdf;
                    self.record_shadow(
                        rec,
                        at,
                        EMITTER_LIGHT,
                        es.wi,
                        es.distance,
                        point,
                        irradiance,
                        visible,
                        beta * e,
                    );
                }
            }
        }
        if let Some(env) = scene.environment.as_deref().filter(|e| e.is_sampleable())
            && let Some(es) = env.sample(self.path_sample(at.index, SLOT_ENVIRONMENT))
        {
            let (f, bsdf_pdf) = bsdf.eval(at.wo, es.wi);
            if f.max_element() > 0.0 && es.pdf > 0.0 {
                let visible = self.unoccluded(at.si, at.from, at.ng, es.wi, f32::INFINITY, None, c);
                let e = f * es.radiance * (power_heuristic(es.pdf, bsdf_pdf) / es.pdf);
                if visible {
                    l += e;
                }
                if R::ACTIVE {
                    let irradiance = es.radiance / es.pdf;
                    self.record_shadow(
                        rec,
                        at,
                        ENVIRONMENT_LIGHT,
                        es.wi,
                        f32::INFINITY,
                        None,
                        irradiance,
                        visible,
                        beta * e,
                    );
                }
            }
        }
        l
    }

    /// Tells `rec` about one next-event estimate (a shadow ray toward `wi`); `radiance` is
    /// what it gives the pixel when visible, path throughput included.
    #[allow(clippy::too_many_arguments)]
    fn record_shadow<R: RayRecorder>(
        &self,
        rec: &mut R,
        at: &Vertex,
        light: usize,
        wi: Vec3,
        distance: f32,
        light_point: Option<Vec3>,
        irradiance: Vec3,
        visible: bool,
        radiance: Vec3,
    ) {
        let Some((ray, t_max, _)) = self.shadow_segment(at.si, at.from, at.ng, wi, distance) else {
            return;
        };
        rec.shadow(&ShadowRecord {
            light,
            ray,
            t_max,
            light_point,
            cos_theta: wi.dot(at.si.n).abs(),
            irradiance,
            traced: true,
            blocked: !visible,
            diffuse: Vec3::ZERO,
            specular: Vec3::ZERO,
            radiance: if visible { radiance } else { Vec3::ZERO },
            local_weight: 1.0,
        });
    }

    /// The shadow ray from the hit toward `wi` that must clear `distance` (infinite: to the
    /// environment or a directional light), its `t_max` and the instance it may skip; None
    /// when the direction degenerates.
    fn shadow_segment(
        &self,
        si: &SurfaceHit,
        from: &ShadowOrigin,
        ng: Vec3,
        wi: Vec3,
        distance: f32,
    ) -> Option<(Ray, f32, u32)> {
        let o = offset_ray_origin(from.p, from.p_error, ng, wi);
        let (d, t_max) = if distance.is_finite() {
            let to = si.p + wi * distance - o;
            let len = to.length();
            (to / len, len * (1.0 - SHADOW_EPSILON))
        } else {
            (wi, f32::INFINITY)
        };
        if !d.is_finite() {
            return None;
        }
        let skip = if from.on_surface {
            self.left_behind(si, ng, wi, d)
        } else {
            NO_INSTANCE
        };
        Some((Ray::new(o, d), t_max, skip))
    }

    /// Whether the shadow ray from the hit toward `wi` clears `distance` (infinite: the
    /// environment or a directional light): no geometry and, in path mode (where area
    /// lights are surfaces), no area light but `light`.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub(super) fn unoccluded(
        &self,
        si: &SurfaceHit,
        from: &ShadowOrigin,
        ng: Vec3,
        wi: Vec3,
        distance: f32,
        light: Option<usize>,
        c: &mut RayCounters,
    ) -> bool {
        let Some((ray, t_max, skip)) = self.shadow_segment(si, from, ng, wi, distance) else {
            return false;
        };
        c.shadow += 1;
        if self.scene.occluded_skipping(&ray, t_max, skip) {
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
