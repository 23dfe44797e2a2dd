//! The built scene: an immutable, render-ready snapshot of a [`SceneDesc`], validated once so
//! the tracer's hot path needs no error handling. Cheap to rebuild for material, light, camera
//! and shading edits: the geometry (transformed triangles and BVHs) is shared through `Arc`
//! and reused whenever the objects' shapes are unchanged.

pub mod assets;
mod build;
pub mod camera;
pub mod emitters;
pub mod environment;
pub mod geometry;
pub mod gltf;
pub mod hit_filter;
pub mod instance;
pub mod light;
pub mod material;
pub mod model_scene;
pub mod normals;
pub mod obj;
pub mod texture;
pub mod transform;

pub use build::{MAX_IMAGE_SIDE, MAX_PIXELS, SceneBuilder, SceneSource};
pub use camera::Camera;
pub use emitters::Emitters;
pub use environment::Environment;
pub use geometry::{Geometry, Hit, PrimRef, SurfaceHit};
pub use light::Light;
pub use material::Material;

use crate::scene_desc::{SceneError, ShadingOverride};
use glam::Vec3;
use std::path::Path;
use std::sync::Arc;

/// Validated render settings (see `RenderDesc` for meanings and defaults).
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub max_depth: u32,
    pub background: Vec3,
    pub shading: ShadingOverride,
    pub seed: u64,
    pub min_contribution: f32,
    pub adaptive_threshold: f32,
    pub adaptive_min_spp: u32,
    pub adaptive_radius: u32,
    pub exposure_ev: f32,
    pub view: crate::scene_desc::View,
    pub integrator: crate::scene_desc::Integrator,
    pub rr_depth: u32,
}

/// A render-ready scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The camera, like every position of the built scene, relative to `origin`.
    pub camera: Camera,
    /// The scene file's coordinates of the built scene's zero (see
    /// [`transform::local_origin`]): zero unless the camera is far from the origin.
    pub origin: glam::DVec3,
    pub settings: RenderSettings,
    /// The scene's materials, then one per OBJ material in use.
    pub materials: Vec<Material>,
    /// Material index of each geometry material slot.
    pub slot_material: Vec<u32>,
    /// Per object: whether shading interpolates vertex normals (after the global override).
    pub object_smooth: Vec<bool>,
    /// Per object: whether shadow rays use the shadow-terminator fix (`terminator_fix`).
    pub object_terminator_fix: Vec<bool>,
    pub lights: Vec<Light>,
    /// Light from infinitely far away (`[environment]`), if the scene has one.
    pub environment: Option<Arc<Environment>>,
    /// The emissive triangles and spheres, sampled as lights.
    pub emitters: Arc<Emitters>,
    pub geometry: Arc<Geometry>,
    /// Which triangle hits the materials reject (cut-outs, culled back faces); None when no
    /// material has such a rule. Rays go through [`Scene::intersect`] and
    /// [`Scene::occluded_skipping`], which apply it.
    pub hit_filter: Option<Arc<hit_filter::HitFilter>>,
    /// Seconds spent reading files for this build (0 when everything came from the cache).
    pub load_seconds: f64,
    /// Non-fatal problems found while building (missing MTL, skipped faces, ...).
    pub warnings: Vec<String>,
    /// What the description's editor says about its materials and lights (the viewer's
    /// document sets it on the scenes it has built); None where nobody says (a headless
    /// render, a file just opened).
    pub revisions: Option<Arc<EditRevisions>>,
}

/// Edit counters of a description's materials and lights, in their order: an entry's counter
/// moves whenever an edit may have changed it, and never returns to an earlier value. Two
/// scenes built from the same document whose counters for material `i` agree have the same
/// description of it, so the re-shading cache need not compare their built materials
/// (only the decoded images they read, which can change on disk under the same description).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct EditRevisions {
    pub materials: Vec<u64>,
    pub lights: Vec<u64>,
}

impl Scene {
    /// The closest hit in (0, t_max), under the materials' rules ([`Scene::hit_filter`]).
    #[inline]
    pub fn intersect(
        &self,
        ray: &crate::math::Ray,
        t_max: f32,
        cost: &mut geometry::TraversalCost,
    ) -> Option<geometry::Hit> {
        self.intersect_skipping(ray, t_max, cost, geometry::NO_INSTANCE)
    }

    /// [`Scene::intersect`], not testing instance `skip` (see [`Geometry::intersect_skipping`]).
    #[inline]
    pub fn intersect_skipping(
        &self,
        ray: &crate::math::Ray,
        t_max: f32,
        cost: &mut geometry::TraversalCost,
        skip: u32,
    ) -> Option<geometry::Hit> {
        self.geometry
            .intersect_filtered(ray, t_max, cost, skip, self.hit_filter.as_deref())
    }

    /// Whether anything blocks the ray in (0, t_max), not testing instance `skip`, under the
    /// materials' rules.
    #[inline]
    pub fn occluded_skipping(&self, ray: &crate::math::Ray, t_max: f32, skip: u32) -> bool {
        self.geometry
            .occluded_filtered(ray, t_max, skip, self.hit_filter.as_deref())
    }

    /// Loads and builds a scene file.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let (desc, source) = SceneSource::read(path)?;
        SceneBuilder::default().build(&desc, &source)
    }

    /// Parses and builds scene text; `file` names it in errors and `base_dir` resolves its
    /// relative mesh paths (for scenes that are not files: tests, embedded scenes, pastes).
    pub fn from_toml_str(text: &str, file: &Path, base_dir: &Path) -> Result<Scene, SceneError> {
        let desc = crate::scene_desc::parse_scene_str(text, file)?;
        let source = SceneSource {
            file: file.to_path_buf(),
            base_dir: base_dir.to_path_buf(),
            text: Some(text.to_string()),
        };
        SceneBuilder::default().build(&desc, &source)
    }

    /// The material at a surface hit.
    #[inline]
    pub fn material_of(&self, slot: u32) -> &Material {
        &self.materials[self.material_index(slot) as usize]
    }

    /// The index in `materials` of a geometry material slot's material.
    #[inline]
    pub fn material_index(&self, slot: u32) -> u32 {
        self.slot_material[slot as usize]
    }

    #[inline]
    pub fn is_smooth(&self, object: u32) -> bool {
        self.object_smooth.get(object as usize).copied().unwrap_or(false)
    }

    #[inline]
    pub fn terminator_fix(&self, object: u32) -> bool {
        self.object_terminator_fix
            .get(object as usize)
            .copied()
            .unwrap_or(false)
    }

    pub fn triangle_count(&self) -> usize {
        self.geometry.triangle_count()
    }

    /// The same scene with another camera (used by the viewer while orbiting).
    pub fn with_camera(&self, camera: Camera) -> Scene {
        let mut s = self.clone();
        s.camera = camera;
        s
    }

    /// The same scene rendered at another resolution (camera aspect follows).
    pub fn with_resolution(&self, width: u32, height: u32) -> Scene {
        let mut s = self.clone();
        s.settings.width = width;
        s.settings.height = height;
        s.camera = s.camera.with_resolution(width, height);
        s
    }
}
