//! Re-shading from cached hits: each pixel's sample 0 keeps a log of the rays its Whitted tree
//! traced (primary, reflection and refraction closest hits, shadow-ray results), in the order
//! the recursion asks for them. While the geometry snapshot is unchanged, the next render of
//! that sample answers each ray from the log instead of tracing it, as long as the ray asked
//! for is the one logged: after a material or light-colour / intensity edit every ray is the
//! same and only shading is recomputed; after a light move its shadow rays differ and are
//! traced; a material weight edit that changes the tree traces from where it diverges. A camera
//! move changes every primary ray, so nothing is reused.
//!
//! Recording costs a render that cannot reuse anything about a tenth of its time (the logs'
//! and values' memory, the key of every ray), and a camera move is usually followed by
//! another (a drag) before anything could re-shade from it. So a render whose camera moved
//! records nothing (it runs as with re-shading off), nor does the same view rendered again
//! (the viewer's full render after a drag's previews); [`PrimaryCache::recording_deferred`]
//! then says so, and an idle viewer records afterwards with a record pass
//! ([`crate::tracer::render::record_tile`] after [`PrimaryCache::resume_recording`]). An edit
//! of anything but the camera that comes before it records as it traces.
//!
//! The image is exactly that of a fresh render: an answer is only given for a ray whose bits
//! (origin, direction, and for shadow rays the distance) hash to the logged ray's 62-bit key
//! at the same position of the same pixel's tree, through the same geometry, and the shading
//! arithmetic is the tracer's own (the log answers [`RayRecorder::intersect`](super::integrator::RayRecorder::intersect) and
//! [`RayRecorder::occluded`](super::integrator::RayRecorder::occluded)). Samples after the first are always traced.
//!
//! Each pixel also keeps sample 0's value as its [`Radiance`] parts (linear in each light's
//! emission) and the set of materials its tree shaded. When nothing but materials and light
//! emissions changed since it was computed, and none of its materials did, the value is
//! re-resolved under the new emissions and nothing is traced or shaded: a light colour or
//! intensity edit re-shades no pixel, a material edit only those that see the material
//! (directly, or in a reflection or refraction). The primary hit's diffuse albedo is factored
//! out too ([`PrimaryRadiance`]), so an albedo edit does not re-shade the pixels that see the
//! material only directly, only those that see it in a reflection or refraction. The bits are
//! a fresh render's: the parts are what the same tree computes, and both resolve them alike.
//!
//! The module is split by what each part does: [`log`] is the per-pixel ray log's format (ops
//! and ray keys), [`store`] the blocks of logs and kept values and how render threads borrow
//! a row of them, [`invalidation`] what an edit changed and so which logs and values still
//! hold, [`recorder`] the [`RayRecorder`](super::integrator::RayRecorder) that answers a
//! sample's rays from its log.

mod invalidation;
mod log;
mod recorder;
mod store;
#[cfg(test)]
mod tests;

pub use recorder::CachedTree;
pub use store::RowEntries;

use crate::scene::camera::Camera;
use crate::scene::{Geometry, Light, Material, Scene};
use glam::Vec3;
use invalidation::ShadingInputs;
use log::Entry;
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use store::{BLOCK, Block, ValueMeta};

/// At most this many 8-byte words of one sample's tree are logged (the rest of the tree is
/// always traced): 48 closest hits (3 words each), or more rays where some are shadow rays
/// (1 word). 48 rays hold every tree of the default scene (its deepest glass trees, at
/// `max_depth` 8, have up to 48 rays; with 24, 12.7k rays of a material edit at 1280x720
/// were traced, 1-4 ms).
pub(super) const MAX_LOGGED_WORDS: usize = 3 * 48;

/// Images whose cache blocks hold more pixels than this (1920 x 1080 and a little more) are
/// not cached: a log holds up to `MAX_LOGGED_WORDS` words (1152 bytes) a pixel and a value 32
/// bytes and up to 12 12-byte parts (about 225 bytes a pixel on the default scene, 1.4 KB at
/// most), so the cache stays under about 2.9 GB at worst. Larger renders trace every ray, as
/// with re-shading off.
pub const MAX_CACHED_PIXELS: u64 = 2_100_000;

/// Whether a render of `scene` may use the cache: the blocks covering its image (whole
/// blocks, so a long thin image counts its padding) hold at most [`MAX_CACHED_PIXELS`].
pub fn cacheable(scene: &Scene) -> bool {
    // The logs and the factored values describe Whitted trees lit by `scene.lights` alone.
    let whitted_only = scene.settings.integrator == crate::scene_desc::Integrator::Whitted
        && scene.environment.is_none()
        && scene.emitters.is_empty();
    // A factored primary albedo is the material's: vertex colours would change it per pixel.
    let no_vertex_colors = scene.geometry.instances.iter().all(|i| i.blas.tri_color.is_empty());
    // Textured roughness and metallic vary what a metal or plastic reflects over the surface,
    // which the values do not record.
    let plain_materials = scene.materials.iter().all(|m| m.surface_map.is_none());
    if !(whitted_only && no_vertex_colors && plain_materials) {
        return false;
    }
    let padded = |n: u32| (n as u64).div_ceil(BLOCK as u64) * BLOCK as u64;
    padded(scene.settings.width) * padded(scene.settings.height) <= MAX_CACHED_PIXELS
}

/// What [`PrimaryCache`] answered since its last [`PrimaryCache::prepare`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Reuse {
    /// Closest hits and shadow-ray results answered from the logs (pixels re-shaded).
    pub hits: u64,
    pub shadow_rays: u64,
    /// Pixels whose sample 0 was re-resolved from its kept value: no ray, no shading.
    pub pixels: u64,
}

/// Per-pixel logs and values of sample 0, kept between renders. Blocks of the image are
/// locked separately and briefly (to re-resolve a row span's kept values and move its logs
/// out and back, never while tracing), so render threads share it.
#[derive(Default)]
pub struct PrimaryCache {
    width: u32,
    height: u32,
    /// Blocks row by row, `width.div_ceil(BLOCK)` a row.
    blocks: Vec<Mutex<Block>>,
    epoch: u32,
    geometry: Option<Arc<Geometry>>,
    /// The hit rules the logs were recorded under.
    hit_filter: Option<Arc<crate::scene::hit_filter::HitFilter>>,
    /// Value reuse: on for shaded views; parts a pixel (`parts_per_pixel`); the epoch
    /// values must carry (bumped whenever an input other than the lights, a material or a
    /// factored emission changes), and the one values that read the lights must carry
    /// (bumped when a light moves or otherwise changes but in a factored emission); the
    /// prepare count, and per material bit the count at which a material with that bit last
    /// changed in anything but its albedo, and in its albedo.
    values: bool,
    per_pixel: usize,
    value_epoch: u32,
    light_epoch: u32,
    generation: u32,
    /// `MATERIAL_BITS` entries each after the first prepare.
    last_change: Vec<u32>,
    last_albedo_change: Vec<u32>,
    inputs: Option<(Vec<Material>, ShadingInputs)>,
    /// The edit counters of the scene `inputs` came from ([`crate::scene::Scene::revisions`]),
    /// and its local origin.
    revisions: Option<Arc<crate::scene::EditRevisions>>,
    origin: glam::DVec3,
    /// The emissions and the materials' albedos values are resolved under in this render.
    lights: Vec<Light>,
    albedos: Vec<Vec3>,
    reused_hits: AtomicU64,
    reused_shadows: AtomicU64,
    reused_pixels: AtomicU64,
    /// Whether this render reads and records the cache (not after a camera move, unless
    /// `record_camera_moves`: see [`PrimaryCache::recording_deferred`]); a render that does
    /// not traces every ray.
    recording: bool,
    /// The camera of the last render (or record pass) that recorded.
    recorded_camera: Option<Camera>,
    /// Record during a render whose camera moved instead of deferring it to a record pass.
    pub record_camera_moves: bool,
}

/// Materials are tracked by `index % MATERIAL_BITS` (sharing a bit only costs re-shading).
const MATERIAL_BITS: usize = 64;

impl PrimaryCache {
    pub fn new() -> Self {
        Self::default()
    }

    /// Whether the last [`PrimaryCache::prepare`]'s render records nothing (nothing was
    /// recorded from its camera, and only the camera changed since the render before): a
    /// record pass would let the next material or light edit re-shade from it.
    pub fn recording_deferred(&self) -> bool {
        !self.recording && !self.blocks.is_empty()
    }

    /// Whether this render reads and records the cache.
    #[inline]
    pub fn is_recording(&self) -> bool {
        self.recording
    }

    /// Lets a record pass ([`crate::tracer::render::record_tile`]) record the scene the cache
    /// was last prepared for; returns whether its render had deferred recording (else there
    /// is nothing to record).
    pub fn resume_recording(&mut self) -> bool {
        let deferred = self.recording_deferred();
        self.recording = true;
        if let Some((_, inputs)) = &self.inputs {
            self.recorded_camera = Some(inputs.scene.camera);
        }
        deferred
    }

    /// Forgets everything and frees the logs (re-shading switched off).
    pub fn clear(&mut self) {
        self.blocks = Vec::new();
        self.recorded_camera = None;
        self.width = 0;
        self.height = 0;
        self.geometry = None;
        self.inputs = None;
    }

    /// Memory the logs and values hold, bytes.
    pub fn bytes(&self) -> usize {
        let per_block = |b: &Block| {
            b.logs
                .iter()
                .map(|e| e.ops.capacity() * size_of::<u64>())
                .sum::<usize>()
                + b.logs.len() * size_of::<Entry>()
                + b.values.len() * size_of::<ValueMeta>()
                + b.parts.len() * size_of::<Vec3>()
        };
        self.blocks
            .iter()
            .filter_map(|b| b.lock().ok().map(|b| per_block(&b)))
            .sum()
    }

    /// What was answered from the cache since [`PrimaryCache::prepare`].
    pub fn reused(&self) -> Reuse {
        Reuse {
            hits: self.reused_hits.load(Ordering::Relaxed),
            shadow_rays: self.reused_shadows.load(Ordering::Relaxed),
            pixels: self.reused_pixels.load(Ordering::Relaxed),
        }
    }
}
