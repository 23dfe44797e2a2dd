//! The ray-tree inspector: one camera sample of one pixel traced again through the very same
//! recursion the renderer runs, with a [`RayRecorder`] that keeps every ray it spawns: what it
//! hit, the normals used, each shading term, the Fresnel weight, and what each branch gives
//! the pixel. The tree's total is the sample's radiance bit for bit (it is the same
//! computation); the per-branch contributions add up to it within rounding.
//!
//! Knows nothing of the GUI: the viewer and `glint inspect` both draw from [`RayTree`].

use super::integrator::{
    Branch, DielectricRecord, EMITTER_LIGHT, ENVIRONMENT_LIGHT, NoteKind, RayKind, RayRecorder, ShadowRecord, Skips,
    Tracer,
};
use super::stats::RayCounters;
use crate::math::Ray;
use crate::math::sampling::PixelSampler;
use crate::scene::geometry::{Hit, PrimRef, SurfaceHit, TraversalCost};
use crate::scene::{Light, Material, Scene};
use crate::scene_desc::SceneDesc;
use glam::Vec3;
use serde::Serialize;
use std::fmt::Write as _;

/// Names to show for objects and lights (the built scene keeps only indices).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneNames {
    pub objects: Vec<String>,
    pub lights: Vec<String>,
}

impl SceneNames {
    /// The names a scene description gives (or the viewer's defaults, "sphere 2", "light 0").
    pub fn from_desc(desc: &SceneDesc) -> Self {
        Self {
            objects: desc
                .objects
                .iter()
                .enumerate()
                .map(|(i, o)| o.display_name(i))
                .collect(),
            lights: desc
                .lights
                .iter()
                .enumerate()
                .map(|(i, l)| l.name.clone().unwrap_or_else(|| format!("light {i}")))
                .collect(),
        }
    }

    pub fn object(&self, i: u32) -> String {
        self.objects
            .get(i as usize)
            .cloned()
            .unwrap_or_else(|| format!("object {i}"))
    }

    pub fn light(&self, i: usize) -> String {
        self.lights.get(i).cloned().unwrap_or_else(|| format!("light {i}"))
    }
}

/// Why a pixel cannot be inspected.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum InspectError {
    /// The pixel lies outside the `width x height` image.
    PixelOutside { x: u32, y: u32, width: u32, height: u32 },
}

impl std::fmt::Display for InspectError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InspectError::PixelOutside { x, y, width, height } => write!(
                f,
                "pixel ({x}, {y}) is outside the {width}x{height} image (x in 0..{width}, y in 0..{height})"
            ),
        }
    }
}

impl std::error::Error for InspectError {}

/// A surface a ray (or a shadow ray's blocker) hit.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct HitInfo {
    /// Object index in the scene file's `[[objects]]`, and its name.
    pub object: u32,
    pub object_name: String,
    pub material: String,
    /// `"sphere"` or `"triangle"`, and its index (triangles in BVH leaf order).
    pub primitive: String,
    pub primitive_index: u32,
    /// Distance along the (unit) ray, world units.
    pub distance: f32,
    pub point: [f32; 3],
    /// Both normals as shading used them: unit, turned toward the incoming ray.
    pub shading_normal: [f32; 3],
    pub geometric_normal: [f32; 3],
    /// Whether the ray arrived on the outward side of the geometric normal (entering glass).
    pub front_face: bool,
    /// Whether shading interpolated vertex normals.
    pub smooth: bool,
}

/// The material terms a surface hit was shaded with.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct MaterialInfo {
    pub albedo: [f32; 3],
    pub specular: [f32; 3],
    pub shininess: f32,
    /// `1 - reflectivity - transparency`: the weight of local (light) shading.
    pub local_weight: f32,
    pub reflectivity: f32,
    pub transparency: f32,
    pub ior: f32,
}

/// A shadow ray toward one light.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ShadowInfo {
    pub light: usize,
    pub light_name: String,
    /// `point`, `directional`, `sphere` or `quad`.
    pub light_kind: &'static str,
    /// The light point sampled (absent for directional lights).
    pub light_point: Option<[f32; 3]>,
    /// `n . wi` with the shading normal.
    pub cos_theta: f32,
    /// Irradiance at normal incidence the light delivers (its one-sample estimate for area lights).
    pub irradiance: [f32; 3],
    /// False when the light is behind the shading surface and no ray was needed.
    pub traced: bool,
    pub blocked: bool,
    /// The closest surface between the point and the light, when blocked.
    pub blocker: Option<HitInfo>,
    /// `albedo / pi * E * cos` and the Blinn-Phong lobe's share (zero when blocked).
    pub diffuse: [f32; 3],
    pub specular: [f32; 3],
}

/// The Fresnel split at a dielectric hit.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct DielectricInfo {
    /// Relative index `n_t / n_i` across the interface.
    pub eta: f32,
    /// Incidence cosine with the shading normal.
    pub cos_i: f32,
    /// Fresnel reflectance F (1 under total internal reflection, 0 with `fresnel = false`).
    pub fresnel: f32,
    /// `1 - F`.
    pub transmittance: f32,
    pub total_internal_reflection: bool,
    /// The radiance scale `1 / eta^2` applied to refracted light.
    pub eta2_factor: f32,
}

/// What a surface's shading terms add to the radiance of the ray that hit it (each already
/// multiplied by its material weight).
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct ShadingTerms {
    pub diffuse: [f32; 3],
    pub specular: [f32; 3],
    /// `local_weight * (diffuse + specular)`.
    pub local: [f32; 3],
    /// `reflectivity * L_mirror`.
    pub mirror: [f32; 3],
    /// `transparency * F * L_reflected`.
    pub dielectric_reflected: [f32; 3],
    /// `transparency * (1 - F) * L_refracted / eta^2`.
    pub refracted: [f32; 3],
}

/// One ray of the tree.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct RayNode {
    pub kind: RayKind,
    /// Which branch spawned it: `primary`, `mirror`, `dielectric_reflection`, `refraction`, `shadow`.
    pub branch: Branch,
    /// Bounces after the primary hit.
    pub depth: u32,
    pub origin: [f32; 3],
    pub direction: [f32; 3],
    /// Where the drawn segment ends: the hit point, the light (or blocker), or a point past
    /// the scene for a miss.
    pub end: [f32; 3],
    /// The integrator's branch throughput (what `min_contribution` is compared with).
    pub throughput: [f32; 3],
    /// What this ray's radiance is multiplied by in its parent's (reflectivity, transparency
    /// times F or `(1 - F) / eta^2`, or the local weight for shadow rays).
    pub factor: f32,
    /// The product of factors from the pixel down to this ray.
    pub weight: f32,
    /// Radiance the ray brings back (for a shadow ray, the light's reflected radiance).
    pub radiance: [f32; 3],
    /// `weight * radiance`: what this whole branch gives the pixel.
    pub contribution: [f32; 3],
    /// None for a miss (and for shadow rays, whose outcome is in `shadow`).
    pub hit: Option<HitInfo>,
    pub material: Option<MaterialInfo>,
    /// The background radiance a miss returned.
    pub background: Option<[f32; 3]>,
    /// Path mode: the emission this ray found (an emissive hit, a visible light or the sky),
    /// MIS weight and path throughput included: what it adds to the pixel.
    pub emitted: Option<[f32; 3]>,
    pub shadow: Option<ShadowInfo>,
    pub dielectric: Option<DielectricInfo>,
    pub terms: Option<ShadingTerms>,
    /// Branches not traced and why (depth limit, contribution cutoff, zero weight).
    pub notes: Vec<String>,
    pub children: Vec<RayNode>,
}

/// Ray counts by kind.
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq, Eq)]
pub struct RayCounts {
    pub primary: u32,
    pub shadow: u32,
    pub reflection: u32,
    pub refraction: u32,
    /// Path-mode bounces.
    pub bounce: u32,
}

impl RayCounts {
    pub fn total(&self) -> u32 {
        self.primary + self.shadow + self.reflection + self.refraction + self.bounce
    }
}

/// One camera sample's ray tree.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct RayTree {
    pub pixel: [u32; 2],
    pub sample: u32,
    pub seed: u64,
    /// The film position the primary ray goes through (pixel plus the sample's offset).
    pub film_position: [f32; 2],
    /// The sample's radiance: exactly the value the renderer adds to the pixel.
    pub radiance: [f32; 3],
    pub rays: RayCounts,
    pub max_depth: u32,
    /// Every point and ray origin of the tree is relative to this point of the scene file
    /// (the built scene's local origin, `Scene::origin`: zero unless the camera is far from
    /// the origin).
    pub scene_origin: [f64; 3],
    pub root: RayNode,
}

/// A ray segment to draw over the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub kind: RayKind,
    pub from: Vec3,
    pub to: Vec3,
    /// Shadow rays: whether something blocks the light.
    pub blocked: bool,
    pub depth: u32,
}

impl RayNode {
    /// This node and every node below it, depth first.
    pub fn walk(&self, f: &mut impl FnMut(&RayNode)) {
        f(self);
        for c in &self.children {
            c.walk(f);
        }
    }
}

impl RayTree {
    /// Every node, depth first, root first.
    pub fn nodes(&self) -> Vec<&RayNode> {
        fn go<'a>(n: &'a RayNode, out: &mut Vec<&'a RayNode>) {
            out.push(n);
            for c in &n.children {
                go(c, out);
            }
        }
        let mut out = Vec::new();
        go(&self.root, &mut out);
        out
    }

    /// The segments to draw, one per traced ray.
    pub fn segments(&self) -> Vec<Segment> {
        let mut out = Vec::new();
        self.root.walk(&mut |n| {
            // A light behind the surface needed no ray.
            if n.shadow.as_ref().is_some_and(|s| !s.traced) {
                return;
            }
            out.push(Segment {
                kind: n.kind,
                from: Vec3::from(n.origin),
                to: Vec3::from(n.end),
                blocked: n.shadow.as_ref().is_some_and(|s| s.blocked),
                depth: n.depth,
            })
        });
        out
    }

    /// The sum of what the tree's leaves give the pixel: every unblocked shadow ray's
    /// reflected light and every miss's background, each times its path weight, and in path
    /// mode every emission a path segment found. Equals `radiance` up to floating-point
    /// rounding (the recursion sums in another order).
    pub fn leaf_sum(&self) -> Vec3 {
        let mut s = Vec3::ZERO;
        self.root.walk(&mut |n| {
            if n.kind == RayKind::Shadow || n.background.is_some() {
                s += Vec3::from(n.contribution);
            }
            if let Some(e) = n.emitted {
                s += Vec3::from(e);
            }
        });
        s
    }

    /// The tree as JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// A readable, indented tree.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let r = &self.rays;
        let _ = writeln!(
            s,
            "pixel ({}, {}) sample {} (seed {}), film position ({:.3}, {:.3})",
            self.pixel[0], self.pixel[1], self.sample, self.seed, self.film_position[0], self.film_position[1]
        );
        let _ = writeln!(
            s,
            "radiance {}   {} rays: {} primary, {} shadow, {} reflection, {} refraction (max depth {})",
            v3(self.radiance),
            r.total(),
            r.primary,
            r.shadow,
            r.reflection,
            r.refraction,
            self.max_depth
        );
        node_text(&mut s, &self.root, 0);
        s
    }
}

fn v3(v: [f32; 3]) -> String {
    format!("({:.4}, {:.4}, {:.4})", v[0], v[1], v[2])
}

fn is_zero(v: [f32; 3]) -> bool {
    v == [0.0; 3]
}

/// One line describing a hit.
pub fn hit_line(h: &HitInfo) -> String {
    format!(
        "hit \"{}\" (object {}, {} {}), material \"{}\", t = {:.4}, point {}",
        h.object_name,
        h.object,
        h.primitive,
        h.primitive_index,
        h.material,
        h.distance,
        v3(h.point)
    )
}

/// One line naming a ray: its branch, weight and contribution.
pub fn node_title(n: &RayNode) -> String {
    match &n.shadow {
        Some(sh) => {
            let state = if !sh.traced {
                "not traced (light behind the surface)".to_string()
            } else if sh.blocked {
                match &sh.blocker {
                    Some(b) => format!("BLOCKED by \"{}\" at t = {:.4}", b.object_name, b.distance),
                    None => "BLOCKED".to_string(),
                }
            } else {
                "lit".to_string()
            };
            format!(
                "shadow -> {} \"{}\": {state}, contributes {}",
                sh.light_kind,
                sh.light_name,
                v3(n.contribution)
            )
        }
        None => format!(
            "{} (depth {}, x{:.4}, path weight {:.4}): radiance {}, contributes {}",
            n.branch.name(),
            n.depth,
            n.factor,
            n.weight,
            v3(n.radiance),
            v3(n.contribution)
        ),
    }
}

fn node_text(s: &mut String, n: &RayNode, indent: usize) {
    let pad = "  ".repeat(indent);
    let _ = writeln!(s, "{pad}{}", node_title(n));
    let pad = "  ".repeat(indent + 1);
    let _ = writeln!(s, "{pad}origin {} direction {}", v3(n.origin), v3(n.direction));
    if let Some(sh) = &n.shadow {
        let _ = writeln!(
            s,
            "{pad}cos {:.4}, irradiance {}, diffuse {}, specular {}",
            sh.cos_theta,
            v3(sh.irradiance),
            v3(sh.diffuse),
            v3(sh.specular)
        );
    }
    if let Some(b) = &n.background {
        let _ = writeln!(s, "{pad}miss: background {}", v3(*b));
    }
    if n.kind == RayKind::Bounce {
        let _ = writeln!(s, "{pad}path throughput {}", v3(n.throughput));
    }
    if let Some(e) = &n.emitted {
        let _ = writeln!(
            s,
            "{pad}emission found: {} (throughput and MIS weight included)",
            v3(*e)
        );
    }
    if let Some(h) = &n.hit {
        let _ = writeln!(s, "{pad}{}", hit_line(h));
        let _ = writeln!(
            s,
            "{pad}shading normal {}, geometric normal {}{}",
            v3(h.shading_normal),
            v3(h.geometric_normal),
            if h.front_face { "" } else { " (back face)" }
        );
    }
    if let Some(t) = &n.terms {
        let _ = writeln!(
            s,
            "{pad}local {} = diffuse {} + specular {}",
            v3(t.local),
            v3(t.diffuse),
            v3(t.specular)
        );
        if !is_zero(t.mirror) {
            let _ = writeln!(s, "{pad}mirror {}", v3(t.mirror));
        }
        if !is_zero(t.dielectric_reflected) || !is_zero(t.refracted) {
            let _ = writeln!(
                s,
                "{pad}dielectric: reflected {}, refracted {}",
                v3(t.dielectric_reflected),
                v3(t.refracted)
            );
        }
    }
    if let Some(d) = &n.dielectric {
        let _ = writeln!(
            s,
            "{pad}Fresnel F = {:.4}, 1 - F = {:.4}, eta = {:.4}, cos_i = {:.4}, 1/eta^2 = {:.4}{}",
            d.fresnel,
            d.transmittance,
            d.eta,
            d.cos_i,
            d.eta2_factor,
            if d.total_internal_reflection {
                " (total internal reflection)"
            } else {
                ""
            }
        );
    }
    for note in &n.notes {
        let _ = writeln!(s, "{pad}note: {note}");
    }
    for c in &n.children {
        node_text(s, c, indent + 1);
    }
}

/// Traces sample `sample` of pixel (`x`, `y`) as the renderer does and returns its ray tree.
/// Always the shaded radiance, whatever `[render] view` says.
pub fn inspect_pixel(
    scene: &Scene,
    names: &SceneNames,
    x: u32,
    y: u32,
    sample: u32,
    skips: Skips,
) -> Result<RayTree, InspectError> {
    let (width, height) = (scene.settings.width, scene.settings.height);
    if x >= width || y >= height {
        return Err(InspectError::PixelOutside { x, y, width, height });
    }
    // The same sample point as `render::trace_sample` (a test holds the two together).
    let key = PixelSampler::new(scene.settings.seed, x, y).sample(sample);
    let (u, v) = key.pixel_offset();
    let lens = key.dimension_2d(1);
    let ray = scene.camera.generate_ray(x as f32 + u, y as f32 + v, lens);
    let tracer = Tracer {
        scene,
        skips,
        sample: key,
    };
    let mut rec = TreeRecorder::new(scene, names);
    let mut c = RayCounters::default();
    let l = if scene.settings.integrator.is_whitted() {
        tracer.radiance_primary_rec(&ray, &mut c, &mut rec)
    } else {
        tracer.radiance_path_rec(&ray, &mut c, &mut rec)
    };
    let root = rec.root.take().unwrap_or_else(|| empty_node(&ray));
    Ok(RayTree {
        pixel: [x, y],
        sample,
        seed: scene.settings.seed,
        film_position: [x as f32 + u, y as f32 + v],
        radiance: l.to_array(),
        rays: rec.counts,
        max_depth: scene.settings.max_depth,
        scene_origin: scene.origin.to_array(),
        root,
    })
}

fn empty_node(ray: &Ray) -> RayNode {
    RayNode {
        kind: RayKind::Primary,
        branch: Branch::Primary,
        depth: 0,
        origin: ray.o.to_array(),
        direction: ray.d.to_array(),
        end: ray.o.to_array(),
        throughput: [1.0; 3],
        factor: 1.0,
        weight: 1.0,
        radiance: [0.0; 3],
        contribution: [0.0; 3],
        hit: None,
        material: None,
        background: None,
        emitted: None,
        shadow: None,
        dielectric: None,
        terms: None,
        notes: Vec::new(),
        children: Vec::new(),
    }
}

fn light_kind(l: &Light) -> &'static str {
    match l {
        Light::Point { .. } => "point",
        Light::Directional { .. } => "directional",
        Light::Sphere { .. } => "sphere",
        Light::Quad(_) => "quad",
    }
}

/// Builds the tree from the integrator's events: a stack of the rays being traced.
struct TreeRecorder<'a> {
    scene: &'a Scene,
    names: &'a SceneNames,
    stack: Vec<RayNode>,
    root: Option<RayNode>,
    counts: RayCounts,
    /// How far a miss's segment is drawn: past the far side of the scene.
    miss_length: f32,
}

impl<'a> TreeRecorder<'a> {
    fn new(scene: &'a Scene, names: &'a SceneNames) -> Self {
        let b = scene.geometry.bounds;
        let miss_length = if b.is_empty() {
            10.0
        } else {
            2.0 * ((b.centroid() - scene.camera.position).length() + b.extent().length())
        };
        Self {
            scene,
            names,
            stack: Vec::new(),
            root: None,
            counts: RayCounts::default(),
            miss_length: miss_length.max(1.0),
        }
    }

    fn hit_info(&self, hit: &Hit, si: &SurfaceHit, m: &Material, n: Vec3, ng: Vec3, front: bool) -> HitInfo {
        let (primitive, primitive_index) = match hit.prim {
            PrimRef::Sphere(i) => ("sphere", i),
            PrimRef::Triangle(i) => ("triangle", i),
        };
        HitInfo {
            object: si.object,
            object_name: self.names.object(si.object),
            material: m.name.clone(),
            primitive: primitive.to_string(),
            primitive_index,
            distance: si.t,
            point: si.p.to_array(),
            shading_normal: n.to_array(),
            geometric_normal: ng.to_array(),
            front_face: front,
            smooth: self.scene.is_smooth(si.object),
        }
    }

    /// The closest surface in front of a blocked shadow ray (the tracer's any-hit query does
    /// not say which it found).
    fn blocker(&self, ray: &Ray, t_max: f32) -> Option<HitInfo> {
        let scene = self.scene;
        let hit = scene.intersect(ray, t_max, &mut TraversalCost::default())?;
        let si = scene.geometry.surface(ray, &hit, |o| scene.is_smooth(o));
        let m = scene.material_of(si.slot);
        let front = ray.d.dot(si.ng) <= 0.0;
        let (ng, n) = if front { (si.ng, si.n) } else { (-si.ng, -si.n) };
        Some(self.hit_info(&hit, &si, m, n, ng, front))
    }

    fn current(&mut self) -> Option<&mut RayNode> {
        self.stack.last_mut()
    }
}

impl RayRecorder for TreeRecorder<'_> {
    const ACTIVE: bool = true;

    fn begin(&mut self, branch: Branch, ray: &Ray, depth: u32, throughput: Vec3, factor: f32) {
        let parent_weight = self.stack.last().map_or(1.0, |p| p.weight);
        let kind = branch.kind();
        match kind {
            RayKind::Primary => self.counts.primary += 1,
            RayKind::Reflection => self.counts.reflection += 1,
            RayKind::Refraction => self.counts.refraction += 1,
            RayKind::Shadow => self.counts.shadow += 1,
            RayKind::Bounce => self.counts.bounce += 1,
        }
        let mut n = empty_node(ray);
        n.kind = kind;
        n.branch = branch;
        n.depth = depth;
        n.end = ray.at(self.miss_length).to_array();
        n.throughput = throughput.to_array();
        n.factor = factor;
        n.weight = parent_weight * factor;
        self.stack.push(n);
    }

    fn hit(&mut self, hit: &Hit, si: &SurfaceHit, m: &Material, n: Vec3, ng: Vec3, front: bool) {
        let info = self.hit_info(hit, si, m, n, ng, front);
        let material = MaterialInfo {
            albedo: m.albedo_at(si.uv, si.color).to_array(),
            specular: m.specular.to_array(),
            shininess: m.shininess,
            local_weight: m.local_weight(),
            reflectivity: m.reflectivity,
            transparency: m.transparency,
            ior: m.ior,
        };
        if let Some(node) = self.current() {
            node.end = si.p.to_array();
            node.hit = Some(info);
            node.material = Some(material);
        }
        // Path vertices sample one BSDF; the Whitted split into terms does not apply.
        let whitted = self.scene.settings.integrator.is_whitted();
        if let Some(node) = self.current().filter(|_| whitted) {
            node.terms = Some(ShadingTerms::default());
        }
    }

    fn miss(&mut self, background: Vec3) {
        if let Some(node) = self.current() {
            node.background = Some(background.to_array());
        }
    }

    fn emission(&mut self, radiance: Vec3) {
        if let Some(node) = self.current() {
            let before = node.emitted.map_or(Vec3::ZERO, Vec3::from);
            node.emitted = Some((before + radiance).to_array());
        }
    }

    fn shadow(&mut self, s: &ShadowRecord) {
        self.counts.shadow += u32::from(s.traced);
        let blocker = if s.blocked { self.blocker(&s.ray, s.t_max) } else { None };
        let light = self.scene.lights.get(s.light);
        let Some(parent) = self.stack.last() else { return };
        let weight = parent.weight * s.local_weight;
        let end = match (&blocker, s.light_point) {
            (Some(b), _) => Vec3::from(b.point),
            (None, Some(p)) => p,
            (None, None) => s.ray.at(self.miss_length),
        };
        let node = RayNode {
            kind: RayKind::Shadow,
            branch: Branch::Shadow,
            depth: parent.depth,
            origin: s.ray.o.to_array(),
            direction: s.ray.d.to_array(),
            end: end.to_array(),
            throughput: parent.throughput,
            factor: s.local_weight,
            weight,
            radiance: s.radiance.to_array(),
            contribution: (weight * s.radiance).to_array(),
            shadow: Some(ShadowInfo {
                light: s.light,
                light_name: match s.light {
                    EMITTER_LIGHT => "emissive surface".to_string(),
                    ENVIRONMENT_LIGHT => "environment".to_string(),
                    i => self.names.light(i),
                },
                light_kind: match s.light {
                    EMITTER_LIGHT => "emitter",
                    ENVIRONMENT_LIGHT => "environment",
                    _ => light.map_or("light", light_kind),
                },
                light_point: s.light_point.map(|p| p.to_array()),
                cos_theta: s.cos_theta,
                irradiance: s.irradiance.to_array(),
                traced: s.traced,
                blocked: s.blocked,
                blocker,
                diffuse: s.diffuse.to_array(),
                specular: s.specular.to_array(),
            }),
            ..empty_node(&s.ray)
        };
        let lw = s.local_weight;
        if let Some(p) = self.current() {
            if let Some(t) = &mut p.terms {
                t.diffuse = (Vec3::from(t.diffuse) + lw * s.diffuse).to_array();
                t.specular = (Vec3::from(t.specular) + lw * s.specular).to_array();
                t.local = (Vec3::from(t.local) + lw * s.radiance).to_array();
            }
            p.children.push(node);
        }
    }

    fn dielectric(&mut self, d: &DielectricRecord) {
        if let Some(node) = self.current() {
            node.dielectric = Some(DielectricInfo {
                eta: d.eta,
                cos_i: d.cos_i,
                fresnel: d.fresnel,
                transmittance: 1.0 - d.fresnel,
                total_internal_reflection: d.total_internal_reflection,
                eta2_factor: 1.0 / (d.eta * d.eta),
            });
        }
    }

    fn note(&mut self, note: NoteKind) {
        if let Some(node) = self.current() {
            node.notes.push(note.describe());
        }
    }

    fn end(&mut self, radiance: Vec3) {
        let Some(mut n) = self.stack.pop() else { return };
        n.radiance = radiance.to_array();
        n.contribution = (n.weight * radiance).to_array();
        match self.stack.last_mut() {
            Some(p) => {
                let part = n.factor * radiance;
                if let Some(t) = &mut p.terms {
                    let slot = match n.branch {
                        Branch::Mirror => Some(&mut t.mirror),
                        Branch::DielectricReflection => Some(&mut t.dielectric_reflected),
                        Branch::Refraction => Some(&mut t.refracted),
                        // A path bounce carries the whole BSDF, not one Whitted term.
                        Branch::Primary | Branch::Shadow | Branch::Bounce => None,
                    };
                    if let Some(slot) = slot {
                        *slot = (Vec3::from(*slot) + part).to_array();
                    }
                }
                p.children.push(n);
            }
            None => self.root = Some(n),
        }
    }
}
