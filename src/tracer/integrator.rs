//! The Whitted recursion: local shading from every light with hard shadows, plus mirror
//! reflection and a smooth dielectric, each branch traced to `max_depth` bounces.
//!
//! Surface response (docs/scene-format.md):
//! `(1 - r - t) * local + r * mirror + t * (F * reflected + (1 - F) * refracted)`,
//! with F the exact Fresnel reflectance (or 0 when `fresnel = false`, 1 under total internal
//! reflection). Refracted radiance is scaled by `1 / eta^2` (radiance compression across the
//! interface, as in pbrt and Mitsuba); through a closed object the factors cancel.

use super::optics::{fresnel_dielectric, reflect, refract, refracted, snell_fresnel};
use super::radiance::{FACTORED_LIGHTS, PrimaryRadiance, Radiance};
use super::shading::{blinn_phong_lobe, brdf_at, specular_brdf};
use super::stats::RayCounters;
use crate::math::Ray;
use crate::math::float::gamma;
use crate::math::float::offset_ray_origin;
use crate::math::sampling::PixelSample;
use crate::scene::geometry::{Hit, NO_INSTANCE, PrimRef, SurfaceHit, TraversalCost};
use crate::scene::material::SurfacePoint;
use crate::scene::{Material, Scene};
use crate::scene_desc::MaterialKind;
use glam::{Vec2, Vec3};
use serde::Serialize;
use std::f32::consts::FRAC_1_PI;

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
    /// A secondary or shadow ray leaving a mesh that lies in one plane (a floor, a wall)
    /// does not test that mesh: it moves away from the plane and cannot hit it
    /// ([`Geometry::plane_left_behind`](crate::scene::Geometry::plane_left_behind)).
    pub plane_left_behind: bool,
}

impl Default for Skips {
    fn default() -> Self {
        Self {
            backfacing_shadow_rays: true,
            zero_weight_branches: true,
            contribution_cutoff: true,
            plane_left_behind: true,
        }
    }
}

impl Skips {
    pub const NONE: Skips = Skips {
        backfacing_shadow_rays: false,
        zero_weight_branches: false,
        contribution_cutoff: false,
        plane_left_behind: false,
    };
}

/// Shadow rays stop this fraction short of a point light, so a light resting on a surface is
/// not shadowed by that surface (pbrt's ShadowEpsilon).
pub(super) const SHADOW_EPSILON: f32 = 1e-4;

/// What a ray is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RayKind {
    Primary,
    Shadow,
    Reflection,
    Refraction,
    /// A path-tracing bounce (path mode), sampled from the whole BSDF.
    Bounce,
}

/// Which term of the surface response a ray belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Branch {
    Primary,
    /// The mirror term, weighted by `reflectivity`.
    Mirror,
    /// The dielectric's reflection, weighted by `transparency * F`.
    DielectricReflection,
    /// The dielectric's transmission, weighted by `transparency * (1 - F) / eta^2`.
    Refraction,
    Shadow,
    /// The next segment of a path (path mode), in the direction the BSDF sampled.
    Bounce,
}

/// [`ShadowRecord::light`] of next-event estimation toward an emissive surface (path mode).
pub const EMITTER_LIGHT: usize = usize::MAX - 1;
/// [`ShadowRecord::light`] of next-event estimation toward the environment (path mode).
pub const ENVIRONMENT_LIGHT: usize = usize::MAX;

impl Branch {
    pub fn kind(self) -> RayKind {
        match self {
            Branch::Primary => RayKind::Primary,
            Branch::Mirror | Branch::DielectricReflection => RayKind::Reflection,
            Branch::Refraction => RayKind::Refraction,
            Branch::Shadow => RayKind::Shadow,
            Branch::Bounce => RayKind::Bounce,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Branch::Primary => "primary",
            Branch::Mirror => "mirror reflection",
            Branch::DielectricReflection => "dielectric reflection",
            Branch::Refraction => "refraction",
            Branch::Shadow => "shadow",
            Branch::Bounce => "path bounce",
        }
    }
}

/// A shadow ray as the tracer evaluated it (see [`RayRecorder::shadow`]).
#[derive(Clone, Copy, Debug)]
pub struct ShadowRecord {
    pub light: usize,
    /// The ray as traced, and the distance it had to clear.
    pub ray: Ray,
    pub t_max: f32,
    /// The sampled point on the light (None for directional lights).
    pub light_point: Option<Vec3>,
    pub cos_theta: f32,
    pub irradiance: Vec3,
    /// False when the light is behind the surface and no ray was traced.
    pub traced: bool,
    pub blocked: bool,
    /// `albedo / pi * E * cos` and the specular lobe's `specular * lobe * E * cos` (0 unless lit).
    pub diffuse: Vec3,
    pub specular: Vec3,
    /// What the tracer added for this light, before the local weight.
    pub radiance: Vec3,
    pub local_weight: f32,
}

/// The Fresnel split at a dielectric hit.
#[derive(Clone, Copy, Debug)]
pub struct DielectricRecord {
    pub eta: f32,
    pub cos_i: f32,
    pub fresnel: f32,
    pub total_internal_reflection: bool,
}

/// A branch the tracer did not follow.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NoteKind {
    /// `depth` reached `max_depth`: no reflection or refraction rays from this hit.
    MaxDepth { max_depth: u32 },
    /// Path mode: Russian roulette ended the path after sampling `bounce`, which it would
    /// have continued with `probability`.
    Roulette { bounce: u32, probability: f32 },
    /// The branch's throughput fell below `min_contribution`.
    BelowCutoff {
        branch: Branch,
        throughput: f32,
        cutoff: f32,
    },
}

impl NoteKind {
    pub fn describe(&self) -> String {
        match *self {
            NoteKind::MaxDepth { max_depth } => {
                format!("max_depth {max_depth} reached: no reflection or refraction rays")
            }
            NoteKind::Roulette { bounce, probability } => {
                format!("Russian roulette ended the path at bounce {bounce} (continue probability {probability:.3})")
            }
            NoteKind::BelowCutoff {
                branch,
                throughput,
                cutoff,
            } => format!(
                "{} not traced: throughput {throughput:.3e} below min_contribution {cutoff:.3e}",
                branch.name()
            ),
        }
    }
}

/// Observes the Whitted recursion (the ray-tree inspector). Every method defaults to doing
/// nothing, and the tracer only does reporting-only work (splitting terms, finding notes)
/// under `if R::ACTIVE`, so with [`NoRecorder`] the monomorphised hot path is the plain one.
pub trait RayRecorder {
    const ACTIVE: bool;
    /// A ray (primary, mirror, dielectric reflection or refraction) starts, `factor` being
    /// what its radiance is multiplied by in its parent's.
    fn begin(&mut self, _branch: Branch, _ray: &Ray, _depth: u32, _throughput: Vec3, _factor: f32) {}
    /// The current ray hit a surface; `n`, `ng` are oriented toward the ray's origin.
    fn hit(&mut self, _hit: &Hit, _si: &SurfaceHit, _m: &Material, _n: Vec3, _ng: Vec3, _front: bool) {}
    fn miss(&mut self, _background: Vec3) {}
    /// Path mode: the current ray's hit (or the light or sky it reached) emits `radiance`
    /// toward the pixel, MIS weight and path throughput included.
    fn emission(&mut self, _radiance: Vec3) {}
    fn shadow(&mut self, _s: &ShadowRecord) {}
    fn dielectric(&mut self, _d: &DielectricRecord) {}
    fn note(&mut self, _note: NoteKind) {}
    /// The current ray returns `radiance`.
    fn end(&mut self, _radiance: Vec3) {}
    /// The closest hit of `ray` (at `depth`): `trace()` unless already known (re-shading,
    /// `tracer::reshade`, answers from a cache). Called whatever `ACTIVE` is.
    #[inline]
    fn intersect(&mut self, _ray: &Ray, _depth: u32, trace: impl FnOnce() -> Option<Hit>) -> Option<Hit> {
        trace()
    }
    /// Whether the shadow ray `ray` (to `t_max`, toward light `light`, from the hit at
    /// `depth`) is blocked: `trace()` unless already known. Called whatever `ACTIVE` is.
    #[inline]
    fn occluded(&mut self, _ray: &Ray, _t_max: f32, _light: usize, _depth: u32, trace: impl FnOnce() -> bool) -> bool {
        trace()
    }
    /// The current ray's hit is shaded with material `index` (of `Scene::materials`). Called
    /// whatever `ACTIVE` is: re-shading keeps which materials a pixel's value depends on.
    #[inline]
    fn material(&mut self, _index: u32) {}
}

/// The recorder of normal rendering: records nothing, costs nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoRecorder;

impl RayRecorder for NoRecorder {
    const ACTIVE: bool = false;
}

/// Traces rays through one scene.
#[derive(Clone, Copy)]
pub struct Tracer<'a> {
    pub scene: &'a Scene,
    pub skips: Skips,
    /// The camera sample being traced: (seed, pixel, index). Area lights take their points
    /// from dimension pairs `2 + light + 16 * depth` of it (0: pixel, 1: lens), so they are
    /// stratified across a pixel's samples and the image stays deterministic.
    pub sample: PixelSample,
}

impl<'a> Tracer<'a> {
    pub fn new(scene: &'a Scene) -> Self {
        Self {
            scene,
            skips: Skips::default(),
            sample: PixelSample::default(),
        }
    }

    /// Radiance along a camera ray.
    #[inline]
    pub fn radiance_primary(&self, ray: &Ray, c: &mut RayCounters) -> Vec3 {
        self.radiance_primary_rec(ray, c, &mut NoRecorder)
    }

    /// [`Self::radiance_primary`], reporting every ray to `rec`.
    #[inline]
    pub fn radiance_primary_rec<R: RayRecorder>(&self, ray: &Ray, c: &mut RayCounters, rec: &mut R) -> Vec3 {
        self.radiance_primary_parts(ray, c, rec).resolve(&self.scene.lights)
    }

    /// [`Self::radiance_primary_rec`] before the lights' emissions and the primary hit's
    /// diffuse albedo are applied (re-shading keeps these parts; `tracer::radiance`).
    #[inline]
    pub fn radiance_primary_parts<R: RayRecorder>(
        &self,
        ray: &Ray,
        c: &mut RayCounters,
        rec: &mut R,
    ) -> PrimaryRadiance {
        c.primary += 1;
        if R::ACTIVE {
            rec.begin(Branch::Primary, ray, 0, Vec3::ONE, 1.0);
        }
        let mut primary = PrimaryRadiance::unfactored(Radiance::ZERO);
        primary.rest = self.radiance_parts(ray, NO_INSTANCE, 0, Vec3::ONE, c, rec, Some(&mut primary));
        if R::ACTIVE {
            rec.end(primary.resolve(&self.scene.lights));
        }
        primary
    }

    /// Radiance arriving at `ray.o` from direction `ray.d`, `depth` bounces after the primary
    /// hit, with `throughput` the weight this branch carries to the pixel.
    pub fn radiance(&self, ray: &Ray, depth: u32, throughput: Vec3, c: &mut RayCounters) -> Vec3 {
        self.radiance_parts(ray, NO_INSTANCE, depth, throughput, c, &mut NoRecorder, None)
            .resolve(&self.scene.lights)
    }

    /// One traced ray (not testing instance `skip`), framed by the recorder's `begin` and
    /// `end`.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn branch<R: RayRecorder>(
        &self,
        branch: Branch,
        (ray, skip): &(Ray, u32),
        depth: u32,
        throughput: Vec3,
        factor: f32,
        c: &mut RayCounters,
        rec: &mut R,
    ) -> Radiance {
        if R::ACTIVE {
            rec.begin(branch, ray, depth, throughput, factor);
        }
        let l = self.radiance_parts(ray, *skip, depth, throughput, c, rec, None);
        if R::ACTIVE {
            rec.end(l.resolve(&self.scene.lights));
        }
        l
    }

    /// The recursion behind [`Self::radiance`], linear in each light's emission, for a ray
    /// that cannot hit instance `skip` ([`Self::spawn`]). At the primary hit (`primary`
    /// given) the diffuse term is factored into `primary` where that is exact
    /// ([`PrimaryRadiance`]), and the rest returned.
    #[allow(clippy::too_many_arguments)]
    fn radiance_parts<R: RayRecorder>(
        &self,
        ray: &Ray,
        skip: u32,
        depth: u32,
        throughput: Vec3,
        c: &mut RayCounters,
        rec: &mut R,
        primary: Option<&mut PrimaryRadiance>,
    ) -> Radiance {
        let scene = self.scene;
        let mut cost = TraversalCost::default();
        let trace = || scene.intersect_skipping(ray, f32::INFINITY, &mut cost, skip);
        let Some(hit) = rec.intersect(ray, depth, trace) else {
            // An environment is seen where the ray escapes; without one, the background.
            let seen = match &scene.environment {
                Some(env) => env.eval(ray.d),
                None => scene.settings.background,
            };
            if R::ACTIVE {
                rec.miss(seen);
            }
            return Radiance::constant(seen);
        };
        // The recorder (the ray-tree inspector) reports texture coordinates; shading reads
        // them only for a textured material.
        let wants_uv = |slot| R::ACTIVE || scene.material_of(slot).reads_uv();
        let si = scene.geometry.surface_with(ray, &hit, |o| scene.is_smooth(o), wants_uv);
        let material = scene.material_index(si.slot);
        rec.material(material);
        let m = &scene.materials[material as usize];
        let wo = -ray.d;
        // Two-sided surfaces: orient both normals toward the viewer.
        let front = wo.dot(si.ng) >= 0.0;
        let (ng, n) = if front { (si.ng, si.n) } else { (-si.ng, -si.n) };
        if R::ACTIVE {
            rec.hit(&hit, &si, m, n, ng, front);
        }

        let mut l = Radiance::ZERO;
        let local_w = m.local_weight();
        // The diffuse term factors out of a constant albedo, for lights that are factored.
        let factorable = matches!(m.kind, MaterialKind::Lambert | MaterialKind::BlinnPhong);
        let mut diffuse = primary
            .filter(|_| factorable && m.albedo_map.is_none() && scene.lights.len() <= FACTORED_LIGHTS)
            .map(|p| {
                p.factored = true;
                p.albedo = m.albedo;
                &mut p.diffuse
            });
        // Without lights or emitters there is no direct light to gather (what `direct` gives
        // is zero): no shadow origin to lift off the mesh, no surface values to look up.
        let lit = !scene.lights.is_empty() || !scene.emitters.is_empty();
        if lit && (local_w > 0.0 || !self.skips.zero_weight_branches) {
            let shadow_from = self.shadow_origin(&hit, &si, ng);
            l = self
                .direct(&si, shadow_from, m, n, ng, wo, depth, c, rec, diffuse.as_deref_mut())
                .scaled(local_w);
            for d in diffuse.into_iter().flatten() {
                *d *= local_w;
            }
        }
        if m.is_emissive()
            && let Some(front) = self.emitting_normal(&hit, &si)
            && wo.dot(front) > 0.0
        {
            l.base += m.emission_at(si.uv);
        }
        if depth >= scene.settings.max_depth {
            if R::ACTIVE && (m.reflectivity > 0.0 || m.transparency > 0.0) {
                rec.note(NoteKind::MaxDepth {
                    max_depth: scene.settings.max_depth,
                });
            }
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
        if let Some(w) = coat_mirror_weight(m, si.uv, si.color, n.dot(wo), local_w) {
            // Metal and plastic: one mirror branch for the coat (or conductor) reflection and
            // the mirror weight, tinted by the Fresnel reflectance.
            if (throughput * w).max_element() >= cutoff && w.max_element() > 0.0 {
                let wr = self.reflected_dir(wo, n, ng, c);
                let child = self.spawn(&si, ng, wr);
                c.reflection += 1;
                let mirror = self.branch(
                    Branch::Mirror,
                    &child,
                    depth + 1,
                    throughput * w,
                    w.max_element(),
                    c,
                    rec,
                );
                l.add_scaled_rgb(&mirror, w);
            } else if R::ACTIVE && w.max_element() > 0.0 {
                note_cutoff(rec, Branch::Mirror, throughput * w, cutoff);
            }
        } else if worth(m.reflectivity) {
            let wr = self.reflected_dir(wo, n, ng, c);
            let child = self.spawn(&si, ng, wr);
            c.reflection += 1;
            let tp = throughput * m.reflectivity;
            let mirror = self.branch(Branch::Mirror, &child, depth + 1, tp, m.reflectivity, c, rec);
            l.add_scaled(&mirror, m.reflectivity);
        } else if R::ACTIVE && m.reflectivity > 0.0 {
            note_cutoff(rec, Branch::Mirror, throughput * m.reflectivity, cutoff);
        }
        if worth(m.transparency) {
            let d = self.dielectric(&si, m, wo, n, ng, front, depth, throughput * m.transparency, c, rec);
            l.add_scaled(&d, m.transparency);
        } else if R::ACTIVE && m.transparency > 0.0 {
            note_cutoff(rec, Branch::Refraction, throughput * m.transparency, cutoff);
        }
        l
    }

    /// The smooth dielectric: Fresnel-weighted reflection plus refraction.
    #[allow(clippy::too_many_arguments)]
    fn dielectric<R: RayRecorder>(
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
        rec: &mut R,
    ) -> Radiance {
        let eta = if entering { m.ior } else { 1.0 / m.ior };
        let cos_i = n.dot(wo).max(0.0);
        let (wt, fixed, f) = dielectric_split(wo, n, ng, eta, m.fresnel);
        c.wrong_side_fixes += fixed as u64;
        if R::ACTIVE {
            rec.dielectric(&DielectricRecord {
                eta,
                cos_i,
                fresnel: f,
                total_internal_reflection: wt.is_none(),
            });
        }
        let cutoff = if self.skips.contribution_cutoff {
            self.scene.settings.min_contribution
        } else {
            0.0
        };
        let mut l = Radiance::ZERO;
        if (f > 0.0 || !self.skips.zero_weight_branches) && (throughput * f).max_element() >= cutoff {
            let wr = self.reflected_dir(wo, n, ng, c);
            c.reflection += 1;
            let (ray, factor) = (self.spawn(si, ng, wr), m.transparency * f);
            let reflected = self.branch(
                Branch::DielectricReflection,
                &ray,
                depth + 1,
                throughput * f,
                factor,
                c,
                rec,
            );
            l.add_scaled(&reflected, f);
        } else if R::ACTIVE && f > 0.0 {
            note_cutoff(rec, Branch::DielectricReflection, throughput * f, cutoff);
        }
        if let Some(wt) = wt {
            let kt = 1.0 - f;
            if (kt > 0.0 || !self.skips.zero_weight_branches) && (throughput * kt).max_element() >= cutoff {
                c.refraction += 1;
                let (ray, factor) = (self.spawn(si, ng, wt), m.transparency * kt / (eta * eta));
                let li = self.branch(Branch::Refraction, &ray, depth + 1, throughput * kt, factor, c, rec);
                l.add_scaled(&li, kt / (eta * eta));
            } else if R::ACTIVE && kt > 0.0 {
                note_cutoff(rec, Branch::Refraction, throughput * kt, cutoff);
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
    pub(super) fn shadow_origin(&self, hit: &Hit, si: &SurfaceHit, ng: Vec3) -> ShadowOrigin {
        let scene = self.scene;
        let on_surface = ShadowOrigin {
            p: si.p,
            p_error: si.p_error,
            on_surface: true,
        };
        let PrimRef::Triangle(i) = hit.prim else {
            return on_surface;
        };
        if !scene.terminator_fix(si.object) || !scene.is_smooth(si.object) {
            return on_surface;
        }
        let g = &scene.geometry;
        let (v, vn) = (g.world_triangle(i), g.world_vertex_normals(i));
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
            return on_surface;
        }
        ShadowOrigin {
            p,
            p_error: si.p_error + gamma(6) * (p.abs() + lift.abs()),
            // Lifted off a planar mesh (by vertex normals that disagree with its plane), a
            // shadow ray can cross the plane: it is tested against it.
            on_surface: lift == Vec3::ZERO,
        }
    }

    /// A secondary ray leaving the surface toward `w`, its origin offset by the hit point's
    /// error bound to the side `w` goes, and the instance it cannot hit.
    #[inline(always)]
    pub(super) fn spawn(&self, si: &SurfaceHit, ng: Vec3, w: Vec3) -> (Ray, u32) {
        let ray = Ray::new(offset_ray_origin(si.p, si.p_error, ng, w), w);
        (ray, self.left_behind(si, ng, w, w))
    }

    /// The instance a ray leaving `si` (its origin offset along `ng` to the side of `side`)
    /// in direction `d` cannot hit, when that skip is on.
    #[inline]
    pub(super) fn left_behind(&self, si: &SurfaceHit, ng: Vec3, side: Vec3, d: Vec3) -> u32 {
        if self.skips.plane_left_behind && si.instance != NO_INSTANCE {
            self.scene.geometry.plane_left_behind(si.instance, ng, side, d)
        } else {
            NO_INSTANCE
        }
    }

    /// Local shading: every light, with an any-hit shadow ray each. With `diffuse` given, the
    /// diffuse term per unit albedo goes there (per light) instead of into the result.
    #[allow(clippy::too_many_arguments)]
    fn direct<R: RayRecorder>(
        &self,
        si: &SurfaceHit,
        shadow_from: ShadowOrigin,
        m: &crate::scene::Material,
        n: Vec3,
        ng: Vec3,
        wo: Vec3,
        depth: u32,
        c: &mut RayCounters,
        rec: &mut R,
        mut diffuse: Option<&mut [f32; FACTORED_LIGHTS]>,
    ) -> Radiance {
        let mut l = Radiance::ZERO;
        // Looked up once per hit: a textured material's values vary over the surface.
        let surface = m.surface_at(si.uv, si.color);
        let albedo = surface.albedo;
        for (li, light) in self.scene.lights.iter().enumerate() {
            let u = if light.is_area() {
                self.sample.dimension_2d(2 + li as u32 + 16 * depth)
            } else {
                (0.5, 0.5)
            };
            let Some(ls) = light.sample(si.p, u) else { continue };
            let cos = n.dot(ls.wi);
            if cos <= 0.0 && self.skips.backfacing_shadow_rays {
                if R::ACTIVE {
                    let o = offset_ray_origin(shadow_from.p, shadow_from.p_error, ng, ls.wi);
                    let record = shadow_record(li, Ray::new(o, ls.wi), 0.0, si.p, &ls, cos, m.local_weight());
                    rec.shadow(&ShadowRecord {
                        traced: false,
                        ..record
                    });
                }
                continue;
            }
            let o = offset_ray_origin(shadow_from.p, shadow_from.p_error, ng, ls.wi);
            let (d, t_max) = if ls.distance.is_finite() {
                let to = si.p + ls.wi * ls.distance - o;
                let len = to.length();
                (to / len, len * (1.0 - SHADOW_EPSILON))
            } else {
                (ls.wi, f32::INFINITY)
            };
            c.shadow += 1;
            let shadow_ray = Ray::new(o, d);
            let skip = if shadow_from.on_surface {
                self.left_behind(si, ng, ls.wi, d)
            } else {
                NO_INSTANCE
            };
            let blocked = cos > 0.0
                && rec.occluded(&shadow_ray, t_max, li, depth, || {
                    self.scene.occluded_skipping(&shadow_ray, t_max, skip)
                });
            if cos <= 0.0 || blocked {
                if R::ACTIVE {
                    let record = shadow_record(li, Ray::new(o, d), t_max, si.p, &ls, cos, m.local_weight());
                    rec.shadow(&ShadowRecord { blocked, ..record });
                }
                continue;
            }
            // Per unit of the light's emission (see `tracer::radiance`).
            let weight = ls.scale * cos;
            let (unit, unit_diffuse) = match diffuse.as_deref_mut().and_then(|d| d.get_mut(li)) {
                Some(d) => {
                    *d += FRAC_1_PI * weight;
                    (specular_brdf(m, n, wo, ls.wi) * weight, *d)
                }
                None => (brdf_at(m, &surface, n, wo, ls.wi) * weight, 0.0),
            };
            let emission = light.emission();
            l.add_light(li, unit, emission);
            if R::ACTIVE {
                let lit = (albedo * unit_diffuse + unit) * emission;
                let e = ls.irradiance * cos;
                let specular = match m.kind {
                    MaterialKind::Lambert => Vec3::ZERO,
                    MaterialKind::BlinnPhong => m.specular * blinn_phong_lobe(m.shininess, n, wo, ls.wi) * e,
                    MaterialKind::Metal | MaterialKind::Plastic => {
                        (brdf_at(m, &surface, n, wo, ls.wi) - albedo * FRAC_1_PI) * e
                    }
                };
                let record = shadow_record(li, Ray::new(o, d), t_max, si.p, &ls, cos, m.local_weight());
                rec.shadow(&ShadowRecord {
                    diffuse: albedo * FRAC_1_PI * e,
                    specular,
                    radiance: lit,
                    ..record
                });
            }
        }
        if !self.scene.emitters.is_empty() {
            l.base += self.emitter_light(si, &shadow_from, m, &surface, n, ng, wo, depth, c);
        }
        l
    }

    /// Light from one point on an emissive primitive (chosen by power) through a shadow
    /// ray: soft shadows that converge with the camera samples, as an area light's do.
    #[allow(clippy::too_many_arguments)]
    fn emitter_light(
        &self,
        si: &SurfaceHit,
        from: &ShadowOrigin,
        m: &Material,
        surface: &SurfacePoint,
        n: Vec3,
        ng: Vec3,
        wo: Vec3,
        depth: u32,
        c: &mut RayCounters,
    ) -> Vec3 {
        let dim = WHITTED_EMITTER_DIMS + depth;
        let Some(es) = self.scene.emitters.sample(si.p, self.sample.dimension_2d(dim)) else {
            return Vec3::ZERO;
        };
        let cos = n.dot(es.wi);
        if cos <= 0.0 || es.wi.dot(ng) <= 0.0 || !self.unoccluded(si, from, ng, es.wi, es.distance, None, c) {
            return Vec3::ZERO;
        }
        brdf_at(m, surface, n, wo, es.wi) * es.radiance * (cos / es.pdf)
    }
}

/// Whitted's sample dimensions for emissive primitives: one pair per depth, far from the
/// area lights' `2 + light + 16 depth`.
const WHITTED_EMITTER_DIMS: u32 = 1 << 16;

/// Whitted's meaning of a metal's or plastic's specular reflection: a mirror branch weighted
/// by its Fresnel reflectance at `cos_o` (Schlick's with F0 = albedo for metal, the coat's
/// dielectric one for plastic) times the local weight, plus `reflectivity`; None for the
/// other kinds, whose mirror is `reflectivity` alone. The rough lobes show in the highlights
/// of lights (local shading); Whitted traces no glossy rays.
#[inline]
fn coat_mirror_weight(m: &Material, uv: Option<Vec2>, color: Option<Vec3>, cos_o: f32, local_w: f32) -> Option<Vec3> {
    let fresnel = match m.kind {
        MaterialKind::Lambert | MaterialKind::BlinnPhong => return None,
        // Only a metal reads its (possibly textured) values here: the other kinds pay nothing.
        MaterialKind::Metal => {
            let s = m.surface_at(uv, color);
            let metal = super::bsdf::schlick(s.albedo, cos_o);
            if s.metallic < 1.0 {
                let coat = fresnel_dielectric(cos_o.max(0.0), m.ior);
                metal * s.metallic + Vec3::splat(coat * (1.0 - s.metallic))
            } else {
                metal
            }
        }
        MaterialKind::Plastic => Vec3::splat(fresnel_dielectric(cos_o.max(0.0), m.ior)),
    };
    Some(fresnel * local_w + Vec3::splat(m.reflectivity))
}

/// Where a hit's shadow rays leave from, before the offset: the hit point, or a point
/// lifted off the surface by the shadow-terminator fix (`on_surface` false).
#[derive(Clone, Copy, Debug)]
pub(super) struct ShadowOrigin {
    pub(super) p: Vec3,
    pub(super) p_error: Vec3,
    pub(super) on_surface: bool,
}

/// A traced, unblocked-by-default shadow record with nothing lit (the caller fills in the rest).
fn shadow_record(
    light: usize,
    ray: Ray,
    t_max: f32,
    p: Vec3,
    ls: &crate::scene::light::LightSample,
    cos: f32,
    local_weight: f32,
) -> ShadowRecord {
    ShadowRecord {
        light,
        ray,
        t_max,
        light_point: ls.distance.is_finite().then(|| p + ls.wi * ls.distance),
        cos_theta: cos,
        irradiance: ls.irradiance,
        traced: true,
        blocked: false,
        diffuse: Vec3::ZERO,
        specular: Vec3::ZERO,
        radiance: Vec3::ZERO,
        local_weight,
    }
}

fn note_cutoff<R: RayRecorder>(rec: &mut R, branch: Branch, throughput: Vec3, cutoff: f32) {
    rec.note(NoteKind::BelowCutoff {
        branch,
        throughput: throughput.max_element(),
        cutoff,
    });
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

/// The refraction `wt` about the shading normal, and whether it had to be bent: smooth
/// normals can send the transmitted ray back out of the geometric surface, in which case it
/// is refracted about `ng`, which cannot (None under total internal reflection either way).
#[inline(always)]
fn bent_if_needed(wt: Option<Vec3>, wo: Vec3, ng: Vec3, eta: f32) -> (Option<Vec3>, bool) {
    match wt {
        Some(t) if t.dot(ng) >= 0.0 => (refract(wo, ng, eta).filter(|t| t.dot(ng) < 0.0), true),
        wt => (wt, false),
    }
}

/// A smooth dielectric seen from `wo` with relative index `eta`: the transmitted direction
/// through the shading normal `n` and whether it had to be bent about `ng`
/// ([`bent_if_needed`]), and the share reflected: 1 under
/// total internal reflection, else the Fresnel reflectance about `n` (0 with `fresnel` off).
/// Snell's cosine is computed once for both.
#[inline(always)]
pub fn dielectric_split(wo: Vec3, n: Vec3, ng: Vec3, eta: f32, fresnel: bool) -> (Option<Vec3>, bool, f32) {
    let cos_i = n.dot(wo).clamp(0.0, 1.0);
    let Some((cos_t, f)) = snell_fresnel(cos_i, eta) else {
        return (None, false, 1.0);
    };
    let (wt, bent) = bent_if_needed(Some(refracted(wo, n, eta, cos_i, cos_t)), wo, ng, eta);
    let f = match wt {
        None => 1.0,
        Some(_) if fresnel => f,
        Some(_) => 0.0,
    };
    (wt, bent, f)
}
