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
//! arithmetic is the tracer's own (the log answers [`RayRecorder::intersect`] and
//! [`RayRecorder::occluded`]). Samples after the first are always traced.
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

use super::integrator::{RayRecorder, Skips};
use super::radiance::{FACTORED_LIGHTS, PrimaryRadiance, resolve_primary};
use crate::math::Ray;
use crate::scene::camera::Camera;
use crate::scene::{Geometry, Hit, Light, Material, PrimRef, RenderSettings, Scene};
use crate::scene_desc::View;
use glam::Vec3;
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// At most this many 8-byte words of one sample's tree are logged (the rest of the tree is
/// always traced): 48 closest hits (3 words each), or more rays where some are shadow rays
/// (1 word). 48 rays hold every tree of the default scene (its deepest glass trees, at
/// `max_depth` 8, have up to 48 rays; with 24, 12.7k rays of a material edit at 1280x720
/// were traced, 1-4 ms).
const MAX_LOGGED_WORDS: usize = 3 * 48;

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

/// One logged ray: its key and what it found. In the log a closest hit takes three words
/// (the key and tag, `t` and `b1`, `b2` and `prim`) and a shadow ray one (the key, its result
/// in the tag): shadow rays are about half of a tree's rays, and with every op 24 bytes the
/// logs were most of the cache's memory and of what a render that records them writes.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Op {
    key: u64,
    /// Closest hit: `t`, barycentrics and primitive (`MISS`, or a sphere with `SPHERE` set).
    /// Shadow ray: `prim` is `CLEAR` or `BLOCKED`.
    t: f32,
    b1: f32,
    b2: f32,
    prim: u32,
}

const MISS: u32 = u32::MAX;
const CLEAR: u32 = u32::MAX - 1;
const BLOCKED: u32 = u32::MAX - 2;
const SPHERE: u32 = 1 << 31;

/// The low bits of an op's first word: what kind of op it is (keys have them zero, [`log_key`]).
const TAG_MASK: u64 = 3;
const TAG_HIT: u64 = 0;
const TAG_CLEAR: u64 = 1;
const TAG_BLOCKED: u64 = 2;

impl Op {
    /// The op's words in the log, and how many of the three it takes.
    #[inline]
    fn words(&self) -> ([u64; 3], usize) {
        let pair = |a: u32, b: u32| a as u64 | (b as u64) << 32;
        match self.prim {
            CLEAR => ([self.key | TAG_CLEAR, 0, 0], 1),
            BLOCKED => ([self.key | TAG_BLOCKED, 0, 0], 1),
            prim => (
                [
                    self.key | TAG_HIT,
                    pair(self.t.to_bits(), self.b1.to_bits()),
                    pair(self.b2.to_bits(), prim),
                ],
                3,
            ),
        }
    }

    /// The op starting at word `at` of a log, and its length in words (None past the end).
    #[inline]
    fn read(log: &[u64], at: usize) -> Option<(Op, usize)> {
        let first = *log.get(at)?;
        let key = first & !TAG_MASK;
        match first & TAG_MASK {
            TAG_CLEAR => Some((Op::shadow(key, false), 1)),
            TAG_BLOCKED => Some((Op::shadow(key, true), 1)),
            TAG_HIT => {
                let (a, b) = (*log.get(at + 1)?, *log.get(at + 2)?);
                let f = |w: u64| f32::from_bits(w as u32);
                let op = Op {
                    key,
                    t: f(a),
                    b1: f(a >> 32),
                    b2: f(b),
                    prim: (b >> 32) as u32,
                };
                Some((op, 3))
            }
            _ => None,
        }
    }

    fn from_hit(key: u64, hit: Option<Hit>) -> Option<Op> {
        let Some(h) = hit else {
            return Some(Op {
                key,
                t: 0.0,
                b1: 0.0,
                b2: 0.0,
                prim: MISS,
            });
        };
        let prim = match h.prim {
            PrimRef::Triangle(i) if i < SPHERE => i,
            PrimRef::Sphere(i) if i < SPHERE - 3 => i | SPHERE,
            // An index that does not fit the encoding: not logged.
            _ => return None,
        };
        Some(Op {
            key,
            t: h.t,
            b1: h.b1,
            b2: h.b2,
            prim,
        })
    }

    fn shadow(key: u64, blocked: bool) -> Op {
        Op {
            key,
            t: 0.0,
            b1: 0.0,
            b2: 0.0,
            prim: if blocked { BLOCKED } else { CLEAR },
        }
    }

    fn is_shadow(&self) -> bool {
        self.prim == CLEAR || self.prim == BLOCKED
    }

    fn hit(&self) -> Option<Hit> {
        let prim = match self.prim {
            MISS => return None,
            p if p & SPHERE != 0 => PrimRef::Sphere(p & !SPHERE),
            p => PrimRef::Triangle(p),
        };
        Some(Hit {
            t: self.t,
            prim,
            b1: self.b1,
            b2: self.b2,
        })
    }
}

/// 64-bit hash of a ray's bits (and a kind word: closest hit, or shadow ray with its `t_max`).
/// The seven words are packed into four 64-bit lanes, each multiplied by its own odd
/// constant (a bijection, so a change confined to one lane always changes the hash), rotated
/// apart and finalised with splitmix64's mixer. The four products are independent, so they
/// overlap, where a chain of seven multiply steps (the key is computed for every ray of
/// every logged tree) took about 3% of a camera move's full-resolution pass.
#[inline]
fn ray_key(ray: &Ray, extra: u32) -> u64 {
    let pair = |a: f32, b: f32| a.to_bits() as u64 | (b.to_bits() as u64) << 32;
    let lanes = [
        pair(ray.o.x, ray.o.y),
        pair(ray.o.z, ray.d.x),
        pair(ray.d.y, ray.d.z),
        extra as u64,
    ];
    const K: [u64; 4] = [
        0x243F_6A88_85A3_08D3,
        0x1319_8A2E_0370_7344,
        0xA409_3822_299F_31D0,
        0x082E_FA98_EC4E_6C89,
    ];
    const M: [u64; 4] = [
        0x9E37_79B9_7F4A_7C15,
        0xC2B2_AE3D_27D4_EB4F,
        0x1656_67B1_9E37_79F9,
        0xD6E8_FEB8_6659_FD93,
    ];
    let mut h = 0u64;
    for k in 0..4 {
        h ^= ((lanes[k] ^ K[k]).wrapping_mul(M[k])).rotate_left(16 * k as u32);
    }
    // splitmix64's finaliser.
    h = (h ^ (h >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h = (h ^ (h >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    h ^ (h >> 31)
}

/// [`ray_key`] with the low bits cleared for the op's tag: the logged key, 62 bits.
#[inline]
fn log_key(ray: &Ray, extra: u32) -> u64 {
    ray_key(ray, extra) & !TAG_MASK
}

/// Kind word of a closest-hit query (shadow queries use their `t_max` bits, never this: a
/// `t_max` is a positive float, whose bits are below 0x7f80_0001).
const CLOSEST: u32 = u32::MAX;

/// Pixel (x, y)'s log, valid when `epoch` equals the cache's.
#[derive(Clone, Debug, Default)]
struct Entry {
    epoch: u32,
    /// The ops, as [`Op::words`].
    ops: Vec<u64>,
}

/// Pixel (x, y)'s kept sample-0 value: its parts (in its block's `parts`: the base, the rest
/// per light, and the primary hit's diffuse term per light packed three to a `Vec3`; see
/// [`PrimaryRadiance`]) hold when `epoch` equals the cache's `value_epoch` (0: never), no
/// material in `materials` changed after `stamp` (but for the albedo of a factored primary
/// material that the tree shades nowhere else), and, if its tree shaded anything (so read
/// the lights), `light_epoch` is the cache's. 32 bytes: the counters are 32-bit (the cache
/// forgets its values before one would wrap).
#[derive(Clone, Copy, Debug, Default)]
struct ValueMeta {
    epoch: u32,
    light_epoch: u32,
    stamp: u32,
    /// The primary hit's material when its diffuse term is factored, else [`NO_PRIMARY`].
    primary: u32,
    /// Bit `i % 64` for each material `i` the tree shaded.
    materials: u64,
    /// The same for the hits after the primary one.
    secondary: u64,
}

const NO_PRIMARY: u32 = u32::MAX;

/// Parts a pixel's value takes with `lights` factored lights: the base, one per light, and
/// the diffuse terms three to a `Vec3`.
fn parts_per_pixel(lights: usize) -> usize {
    1 + lights + lights.div_ceil(3)
}

/// The cache is kept in square blocks of this many pixels a side, each under its own lock.
const BLOCK: usize = 64;

/// One `BLOCK` x `BLOCK` block of the image, row by row: the logs, and the values laid out
/// contiguously (`per_pixel` parts a pixel). A tile of the same size then reads one
/// contiguous run of memory, which the hardware prefetcher follows; with one row of the
/// image per lock a tile read 64 short runs (the light-colour edit's full-resolution pass is
/// a pass over this memory and the film).
#[derive(Default)]
struct Block {
    logs: Vec<Entry>,
    values: Vec<ValueMeta>,
    parts: Vec<Vec3>,
}

/// Everything a pixel's sample-0 value reads but the materials and the factored lights'
/// emissions (the geometry is compared by snapshot identity).
#[derive(Clone, Debug, PartialEq)]
struct ShadingInputs {
    /// With the emission of the first [`FACTORED_LIGHTS`] zeroed. Only trees that shade a
    /// surface read them: a pixel whose primary ray sees the background does not.
    lights: Vec<Light>,
    scene: SceneInputs,
}

/// [`ShadingInputs`] but the lights.
#[derive(Clone, Debug, PartialEq)]
struct SceneInputs {
    camera: Camera,
    settings: RenderSettings,
    skips: Skips,
    slot_material: Vec<u32>,
    object_smooth: Vec<bool>,
    object_terminator_fix: Vec<bool>,
    materials: usize,
}

impl ShadingInputs {
    fn of(scene: &Scene, skips: Skips) -> Self {
        let lights = scene.lights.iter().enumerate();
        Self {
            scene: SceneInputs {
                camera: scene.camera,
                settings: scene.settings.clone(),
                skips,
                slot_material: scene.slot_material.clone(),
                object_smooth: scene.object_smooth.clone(),
                object_terminator_fix: scene.object_terminator_fix.clone(),
                materials: scene.materials.len(),
            },
            lights: lights
                .map(|(i, l)| {
                    if i < FACTORED_LIGHTS {
                        l.with_emission(Vec3::ZERO)
                    } else {
                        *l
                    }
                })
                .collect(),
        }
    }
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

    /// Prepares the cache for rendering `scene` with `skips`: keeps the logs if its geometry
    /// snapshot is the one they were recorded through (and the image size is the same), else
    /// forgets them (in O(1), by moving to a new epoch); keeps the values whose inputs did not
    /// change. Returns whether the logs were kept.
    pub fn prepare(&mut self, scene: &Scene, skips: Skips) -> bool {
        let (w, h) = (scene.settings.width, scene.settings.height);
        let per_pixel = parts_per_pixel(scene.lights.len().min(FACTORED_LIGHTS));
        if self.width != w || self.height != h || self.per_pixel != per_pixel || self.blocks.is_empty() {
            self.width = w;
            self.height = h;
            self.per_pixel = per_pixel;
            let block = || Block {
                logs: vec![Entry::default(); BLOCK * BLOCK],
                values: vec![ValueMeta::default(); BLOCK * BLOCK],
                parts: vec![Vec3::ZERO; BLOCK * BLOCK * per_pixel],
            };
            let count = (w as usize).div_ceil(BLOCK) * (h as usize).div_ceil(BLOCK);
            self.blocks = (0..count).map(|_| Mutex::new(block())).collect();
            // Fresh entries carry epoch 0; the cache's starts above it.
            self.epoch = 1;
            self.geometry = None;
            self.inputs = None;
            self.recorded_camera = None;
        }
        // Cut-outs and culled faces decide hits as the geometry does.
        let kept = self.geometry.as_ref().is_some_and(|g| Arc::ptr_eq(g, &scene.geometry))
            && self.hit_filter == scene.hit_filter;
        if !kept {
            self.next_epoch();
        }
        self.geometry = Some(scene.geometry.clone());
        self.hit_filter = scene.hit_filter.clone();
        self.next_generation();
        self.last_change.resize(MATERIAL_BITS, 0);
        self.last_albedo_change.resize(MATERIAL_BITS, 0);
        let inputs = ShadingInputs::of(scene, skips);
        // The cache holds nothing recorded from this camera (every primary ray differs from
        // the logged ones), and since the last render nothing but the camera changed: a camera
        // move, or the same view again (the viewer's full render after a drag's previews).
        // Such a render records nothing; an edit of anything else (a material or light
        // slider, which re-renders many times from here) records as it traces.
        let unrecorded = self.recorded_camera.is_some_and(|c| c != inputs.scene.camera);
        let only_camera = self.inputs.as_ref().is_some_and(|(materials, prev)| {
            *materials == scene.materials
                && prev.lights == inputs.lights
                && prev.scene
                    == SceneInputs {
                        camera: prev.scene.camera,
                        ..inputs.scene.clone()
                    }
        });
        self.recording = !(unrecorded && only_camera) || self.record_camera_moves;
        if self.recording {
            self.recorded_camera = Some(inputs.scene.camera);
        }
        match &self.inputs {
            Some((materials, prev)) if kept && prev.scene == inputs.scene => {
                if prev.lights != inputs.lights {
                    self.light_epoch += 1;
                }
                for (i, (a, b)) in materials.iter().zip(&scene.materials).enumerate() {
                    if a == b {
                        continue;
                    }
                    let albedo_only = a.albedo_map.is_none()
                        && *b
                            == Material {
                                albedo: b.albedo,
                                ..a.clone()
                            };
                    let changes = if albedo_only {
                        &mut self.last_albedo_change
                    } else {
                        &mut self.last_change
                    };
                    changes[i % MATERIAL_BITS] = self.generation;
                }
            }
            // Values start at epoch 0, the cache's is 1 after its first prepare.
            _ => self.value_epoch += 1,
        }
        self.inputs = Some((scene.materials.clone(), inputs));
        self.values = scene.settings.view == View::Shaded;
        self.lights = scene.lights.clone();
        self.albedos = scene.materials.iter().map(|m| m.albedo).collect();
        self.reused_hits.store(0, Ordering::Relaxed);
        self.reused_shadows.store(0, Ordering::Relaxed);
        self.reused_pixels.store(0, Ordering::Relaxed);
        kept
    }

    /// Counts a prepare; first forgets the values if a counter could wrap in it.
    fn next_generation(&mut self) {
        if [self.generation, self.value_epoch, self.light_epoch].contains(&u32::MAX) {
            self.forget_values();
        }
        self.generation += 1;
    }

    /// Forgets every kept value and restarts the counters they are checked against (before
    /// one of them would wrap).
    fn forget_values(&mut self) {
        for block in &self.blocks {
            if let Ok(mut b) = block.lock() {
                b.values.fill(ValueMeta::default());
            }
        }
        self.last_change.fill(0);
        self.last_albedo_change.fill(0);
        self.generation = 0;
        self.light_epoch = 0;
        // Kept values are at epoch 0 now, which never holds.
        self.value_epoch = 1;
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

    fn next_epoch(&mut self) {
        match self.epoch.checked_add(1) {
            Some(e) => self.epoch = e,
            None => {
                // After 4 billion geometry edits, really clear so an old epoch cannot return.
                for block in &self.blocks {
                    if let Ok(mut b) = block.lock() {
                        b.logs.fill(Entry::default());
                    }
                }
                self.epoch = 1;
            }
        }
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

    /// Whether a kept value still holds.
    #[inline]
    fn holds(&self, v: &ValueMeta) -> bool {
        if v.epoch != self.value_epoch || (v.materials != 0 && v.light_epoch != self.light_epoch) {
            return false;
        }
        // The primary material's albedo is re-read unless the tree shades that material again.
        let albedo_free = match v.primary {
            NO_PRIMARY => 0,
            p => (1u64 << (p as usize % MATERIAL_BITS)) & !v.secondary,
        };
        let mut m = v.materials;
        while m != 0 {
            let bit = m.trailing_zeros() as usize;
            let changed = |c: &Vec<u32>| c.get(bit).is_none_or(|&c| c > v.stamp);
            if changed(&self.last_change) || (albedo_free & (1 << bit) == 0 && changed(&self.last_albedo_change)) {
                return false;
            }
            m &= m - 1;
        }
        true
    }

    /// A kept value's parts resolved under this render's emissions and albedos.
    #[inline]
    fn resolve(&self, v: &ValueMeta, parts: &[Vec3]) -> Vec3 {
        let lights = self.lights.len().min(FACTORED_LIGHTS);
        let (base, rest, packed) = (parts[0], &parts[1..1 + lights], &parts[1 + lights..]);
        let mut diffuse = [0.0; FACTORED_LIGHTS];
        for (d, p) in diffuse.chunks_mut(3).zip(packed) {
            d.copy_from_slice(&p.to_array()[..d.len()]);
        }
        let albedo = match v.primary {
            NO_PRIMARY => Vec3::ZERO,
            p => self.albedos.get(p as usize).copied().unwrap_or(Vec3::ZERO),
        };
        resolve_primary(base, rest, &diffuse[..lights], albedo, &self.lights)
    }

    /// Takes row `y`'s pixels at `x0, x0 + stride, ...` below `x1` for one render thread: the
    /// kept values that still hold, re-resolved under this render's emissions, and the logs
    /// of the others, moved out to trace against without holding the lock;
    /// [`PrimaryCache::write_row`] puts them back.
    pub fn read_row(&self, y: u32, x0: u32, x1: u32, stride: u32) -> RowEntries {
        // Not recording: an empty span, so every pixel is traced without the cache.
        let x1 = if self.recording { x1 } else { x0 };
        let stride = stride.max(1) as usize;
        let span = (x1.saturating_sub(x0) as usize).div_ceil(stride);
        let mut entries = Vec::with_capacity(span);
        let mut kept = Vec::with_capacity(span);
        let mut blocks = BlockWalk::new(self, y);
        let n = self.per_pixel;
        for x in (x0 as usize..x1 as usize).step_by(stride) {
            // A pixel outside the image, or a poisoned lock: the rest of the span is traced.
            let Some((b, i)) = blocks.at(x) else { break };
            let Block { logs, values, parts } = b;
            let value =
                (self.values && self.holds(&values[i])).then(|| self.resolve(&values[i], &parts[i * n..(i + 1) * n]));
            entries.push(if value.is_some() {
                Entry::default()
            } else {
                std::mem::take(&mut logs[i])
            });
            kept.push(value);
        }
        RowEntries {
            y,
            x0,
            stride: stride as u32,
            entries,
            kept,
            fresh: Vec::new(),
            fresh_parts: Vec::new(),
            per_pixel: self.per_pixel,
            lights: self.lights.len().min(FACTORED_LIGHTS),
            epoch: self.epoch,
            values: self.values,
            reused: Reuse::default(),
        }
    }

    /// Puts back logs taken with [`PrimaryCache::read_row`] (and updated while tracing), and
    /// keeps the values traced.
    pub fn write_row(&self, row: RowEntries) {
        self.reused_hits.fetch_add(row.reused.hits, Ordering::Relaxed);
        self.reused_shadows.fetch_add(row.reused.shadow_rays, Ordering::Relaxed);
        self.reused_pixels.fetch_add(row.reused.pixels, Ordering::Relaxed);
        if self.blocks.is_empty() {
            // Never prepared (or cleared): nothing was read, nothing to keep.
            return;
        }
        let (x0, stride) = (row.x0 as usize, row.stride as usize);
        let mut blocks = BlockWalk::new(self, row.y);
        for (k, (e, kept)) in row.entries.into_iter().zip(&row.kept).enumerate() {
            if kept.is_none()
                && let Some((b, i)) = blocks.at(x0 + k * stride)
            {
                b.logs[i] = e;
            }
        }
        let n = self.per_pixel;
        for (f, src) in row.fresh.iter().zip(row.fresh_parts.chunks_exact(n)) {
            let Some((b, i)) = blocks.at(x0 + f.index as usize * stride) else {
                continue;
            };
            if let (Some(v), Some(p)) = (b.values.get_mut(i), b.parts.get_mut(i * n..(i + 1) * n)) {
                *v = ValueMeta {
                    epoch: self.value_epoch,
                    light_epoch: self.light_epoch,
                    stamp: self.generation,
                    primary: f.primary,
                    materials: f.materials,
                    secondary: f.secondary,
                };
                p.copy_from_slice(src);
            }
        }
    }
}

/// Walks one image row's pixels left to right through the blocks, holding the lock of the
/// block the last pixel asked for.
struct BlockWalk<'a> {
    cache: &'a PrimaryCache,
    y: usize,
    held: Option<(usize, std::sync::MutexGuard<'a, Block>)>,
}

impl<'a> BlockWalk<'a> {
    fn new(cache: &'a PrimaryCache, y: u32) -> Self {
        Self {
            cache,
            y: y as usize,
            held: None,
        }
    }

    /// Pixel `x`'s block and its index there (None outside the image or if the lock is
    /// poisoned).
    #[inline(always)]
    fn at(&mut self, x: usize) -> Option<(&mut Block, usize)> {
        let c = self.cache;
        if x >= c.width as usize || self.y >= c.height as usize {
            return None;
        }
        let block = (self.y / BLOCK) * (c.width as usize).div_ceil(BLOCK) + x / BLOCK;
        if self.held.as_ref().is_none_or(|(b, _)| *b != block) {
            self.lock(block)?;
        }
        let (_, guard) = self.held.as_mut()?;
        Some((&mut **guard, (self.y % BLOCK) * BLOCK + x % BLOCK))
    }

    /// Moves to `block`'s lock (once a block per row span, so kept out of line).
    #[inline(never)]
    fn lock(&mut self, block: usize) -> Option<()> {
        // Released before the next is taken.
        self.held = None;
        self.held = Some((block, self.cache.blocks.get(block)?.lock().ok()?));
        Some(())
    }
}

/// A span of one row's pixels being traced by one render thread.
pub struct RowEntries {
    y: u32,
    x0: u32,
    stride: u32,
    entries: Vec<Entry>,
    /// Per pixel of the span: its kept value, if it holds (then its log stays in the cache).
    kept: Vec<Option<Vec3>>,
    /// Values traced in the span, to keep, and their parts, `per_pixel` each.
    fresh: Vec<Fresh>,
    fresh_parts: Vec<Vec3>,
    per_pixel: usize,
    lights: usize,
    epoch: u32,
    values: bool,
    reused: Reuse,
}

impl RowEntries {
    /// Index in the span of pixel `x`.
    #[inline]
    fn index(&self, x: u32) -> Option<usize> {
        let dx = x.checked_sub(self.x0)?;
        dx.is_multiple_of(self.stride)
            .then_some((dx / self.stride) as usize)
            .filter(|&i| i < self.entries.len())
    }

    /// Pixel `x`'s sample-0 value from its kept value, if that holds (counted as reused).
    #[inline]
    pub fn kept_value(&mut self, x: u32) -> Option<Vec3> {
        let v = self.kept.get(self.index(x)?).copied().flatten()?;
        self.reused.pixels += 1;
        Some(v)
    }

    /// The recorder for pixel `x`'s sample 0 (None if `x` is not in the span, or its value
    /// is kept).
    pub fn recorder(&mut self, x: u32) -> Option<CachedTree<'_>> {
        let i = self.index(x)?;
        if self.kept[i].is_some() {
            return None;
        }
        if self.values && self.fresh.capacity() == 0 {
            // Once a span, sized for every pixel of it (it is usually all or none).
            self.fresh.reserve(self.entries.len());
            self.fresh_parts.reserve(self.entries.len() * self.per_pixel);
        }
        let entry = &mut self.entries[i];
        if entry.epoch != self.epoch {
            entry.ops.clear();
            entry.epoch = self.epoch;
        }
        Some(CachedTree {
            keep: self.values.then_some(Keep {
                index: i as u32,
                lights: self.lights,
                fresh: &mut self.fresh,
                parts: &mut self.fresh_parts,
            }),
            materials: 0,
            secondary: 0,
            primary: None,
            ops: &mut entry.ops,
            cursor: 0,
            diverged: false,
            reused: &mut self.reused,
        })
    }
}

/// A value traced in a span: its index in the span and what its [`ValueMeta`] records.
struct Fresh {
    index: u32,
    primary: u32,
    materials: u64,
    secondary: u64,
}

/// Where a traced value goes in its span.
struct Keep<'a> {
    index: u32,
    /// Factored lights (the value takes `parts_per_pixel(lights)` parts).
    lights: usize,
    fresh: &'a mut Vec<Fresh>,
    parts: &'a mut Vec<Vec3>,
}

/// Answers one sample's rays from its log while they match it, traces (and logs) the rest;
/// keeps its value.
pub struct CachedTree<'a> {
    /// Where the value goes (None when values are not kept: views other than shaded).
    keep: Option<Keep<'a>>,
    /// Materials shaded so far by this trace; the same after the primary hit; the primary
    /// hit's material.
    materials: u64,
    secondary: u64,
    primary: Option<u32>,
    ops: &'a mut Vec<u64>,
    /// The word the next op starts at.
    cursor: usize,
    diverged: bool,
    reused: &'a mut Reuse,
}

impl CachedTree<'_> {
    /// Whether this sample's value is kept (and [`CachedTree::keep_value`] should be called).
    pub fn keeps_values(&self) -> bool {
        self.keep.is_some()
    }

    /// Keeps `value`, this trace's result.
    #[inline]
    pub fn keep_value(&mut self, value: &PrimaryRadiance) {
        if let Some(k) = &mut self.keep {
            let primary = self.primary.filter(|_| value.factored).unwrap_or(NO_PRIMARY);
            k.fresh.push(Fresh {
                index: k.index,
                primary,
                materials: self.materials,
                secondary: self.secondary,
            });
            let lights = k.lights;
            k.parts.push(value.rest.base);
            k.parts.extend(&value.rest.per_light[..lights]);
            k.parts.extend(value.diffuse[..lights].chunks(3).map(|d| {
                let mut packed = [0.0; 3];
                packed[..d.len()].copy_from_slice(d);
                Vec3::from(packed)
            }));
        }
    }

    /// The logged op for `key` at the current position, if the tree has not diverged.
    #[inline]
    fn replay(&mut self, key: u64, shadow: bool) -> Option<Op> {
        if self.diverged {
            return None;
        }
        match Op::read(self.ops, self.cursor) {
            Some((op, len)) if op.key == key && op.is_shadow() == shadow => {
                self.cursor += len;
                Some(op)
            }
            // Another shadow ray in a shadow ray's place (a light moved): the tree's shape
            // does not depend on shadow results, so the rest of the log still applies; this
            // op is overwritten by `log` (with one of the same length).
            Some((op, _)) if shadow && op.is_shadow() => None,
            // From here on the tree differs from the logged one: log it anew.
            _ => {
                self.diverged = true;
                self.ops.truncate(self.cursor);
                None
            }
        }
    }

    /// Logs a traced op at the current position (overwriting a replaced shadow op).
    #[inline]
    fn log(&mut self, op: Option<Op>) {
        let Some(op) = op else {
            // Not encodable: the log stops here, the rest of the tree is traced.
            self.diverged = true;
            self.ops.truncate(self.cursor);
            return;
        };
        let (words, len) = op.words();
        if self.cursor < self.ops.len() {
            // Only ever a shadow op over the shadow op `replay` let through, but a log is
            // never read past a mismatched length.
            if len == 1 && self.ops[self.cursor] & TAG_MASK != TAG_HIT {
                self.ops[self.cursor] = words[0];
                self.cursor += 1;
                return;
            }
            self.diverged = true;
            self.ops.truncate(self.cursor);
        }
        if self.ops.len() + len <= MAX_LOGGED_WORDS {
            self.ops.extend_from_slice(&words[..len]);
            self.cursor += len;
        }
    }
}

impl RayRecorder for CachedTree<'_> {
    const ACTIVE: bool = false;

    #[inline]
    fn intersect(&mut self, ray: &Ray, _depth: u32, trace: impl FnOnce() -> Option<Hit>) -> Option<Hit> {
        let key = log_key(ray, CLOSEST);
        if let Some(op) = self.replay(key, false) {
            self.reused.hits += 1;
            return op.hit();
        }
        let hit = trace();
        self.log(Op::from_hit(key, hit));
        hit
    }

    #[inline]
    fn occluded(&mut self, ray: &Ray, t_max: f32, _light: usize, _depth: u32, trace: impl FnOnce() -> bool) -> bool {
        let key = log_key(ray, t_max.to_bits());
        if let Some(op) = self.replay(key, true) {
            self.reused.shadow_rays += 1;
            return op.prim == BLOCKED;
        }
        let blocked = trace();
        self.log(Some(Op::shadow(key, blocked)));
        blocked
    }

    #[inline]
    fn material(&mut self, index: u32) {
        let bit = 1 << (index as usize % MATERIAL_BITS);
        self.materials |= bit;
        // The first hit shaded is the primary one.
        match self.primary {
            None => self.primary = Some(index),
            Some(_) => self.secondary |= bit,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracer::radiance::Radiance;
    use glam::Vec3;

    #[test]
    fn ops_round_trip_hits() {
        for hit in [
            None,
            Some(Hit {
                t: 1.5,
                prim: PrimRef::Triangle(12345),
                b1: 0.25,
                b2: 0.5,
            }),
            Some(Hit {
                t: 0.1,
                prim: PrimRef::Sphere(7),
                b1: 0.0,
                b2: 0.0,
            }),
        ] {
            let op = Op::from_hit(4, hit).expect("encodable");
            assert_eq!(op.hit(), hit);
            let (words, len) = op.words();
            assert_eq!(len, 3);
            assert_eq!(Op::read(&words, 0), Some((op, 3)), "round trip through the log's words");
        }
        for blocked in [false, true] {
            let op = Op::shadow(8, blocked);
            let (words, len) = op.words();
            assert_eq!(len, 1, "a shadow ray is one word");
            assert_eq!(Op::read(&words[..1], 0), Some((op, 1)));
        }
        assert_eq!(Op::read(&[4 | TAG_HIT, 0], 0), None, "a hit cut short is not read");
        let huge = Hit {
            t: 1.0,
            prim: PrimRef::Triangle(SPHERE),
            b1: 0.0,
            b2: 0.0,
        };
        assert!(Op::from_hit(1, Some(huge)).is_none(), "unencodable hits are not logged");
    }

    #[test]
    fn keys_tell_rays_and_kinds_apart() {
        let r = Ray::new(Vec3::new(0.0, 1.0, 2.0), Vec3::new(0.0, 0.0, -1.0));
        let nudged = Ray::new(Vec3::new(0.0, 1.0, f32::from_bits(2.0f32.to_bits() + 1)), r.d);
        assert_eq!(log_key(&r, CLOSEST), log_key(&r, CLOSEST));
        assert_ne!(log_key(&r, CLOSEST), log_key(&nudged, CLOSEST));
        assert_ne!(log_key(&r, CLOSEST), log_key(&r, 3.0f32.to_bits()));
        assert_ne!(log_key(&r, 3.0f32.to_bits()), log_key(&r, 3.5f32.to_bits()));
    }

    /// Every ray and kind word one or two bit flips away from a ray gets its own logged key
    /// (62 bits): all 224 single flips and all 25k pairs of flips give distinct keys.
    #[test]
    fn keys_of_nearby_rays_are_all_distinct() {
        let words = |r: &Ray, e: u32| {
            [r.o.x, r.o.y, r.o.z, r.d.x, r.d.y, r.d.z]
                .map(f32::to_bits)
                .into_iter()
                .chain([e])
                .collect::<Vec<_>>()
        };
        let key_of = |w: &[u32]| {
            let f = |k: usize| f32::from_bits(w[k]);
            log_key(
                &Ray::new(Vec3::new(f(0), f(1), f(2)), Vec3::new(f(3), f(4), f(5))),
                w[6],
            )
        };
        let base = words(
            &Ray::new(Vec3::new(0.5, 1.25, -3.0), Vec3::new(0.0, -0.6, 0.8)),
            CLOSEST,
        );
        let flip = |w: &mut Vec<u32>, bit: usize| w[bit / 32] ^= 1 << (bit % 32);
        let mut keys = std::collections::HashSet::new();
        assert!(keys.insert(key_of(&base)));
        for a in 0..224 {
            let mut w = base.clone();
            flip(&mut w, a);
            assert!(keys.insert(key_of(&w)), "flip {a}");
            for b in a + 1..224 {
                let mut w2 = w.clone();
                flip(&mut w2, b);
                assert!(keys.insert(key_of(&w2)), "flips {a} and {b}");
            }
        }
    }

    /// A replay answers only while the asked rays match the log, then logs the new tree.
    #[test]
    fn replay_stops_at_the_first_different_ray() {
        let a = Ray::new(Vec3::ZERO, Vec3::X);
        let b = Ray::new(Vec3::ZERO, Vec3::Y);
        let c = Ray::new(Vec3::ZERO, Vec3::Z);
        let hit = |t| {
            Some(Hit {
                t,
                prim: PrimRef::Sphere(0),
                b1: 0.0,
                b2: 0.0,
            })
        };
        fn tree<'a>(ops: &'a mut Vec<u64>, reused: &'a mut Reuse) -> CachedTree<'a> {
            CachedTree {
                keep: None,
                materials: 0,
                secondary: 0,
                primary: None,
                ops,
                cursor: 0,
                diverged: false,
                reused,
            }
        }
        let mut ops = Vec::new();
        let mut reused = Reuse::default();
        {
            let mut t = tree(&mut ops, &mut reused);
            assert_eq!(t.intersect(&a, 0, || hit(1.0)), hit(1.0));
            assert!(t.occluded(&b, 2.0, 0, 0, || true));
            assert_eq!(t.intersect(&c, 1, || None), None);
        }
        assert_eq!(ops.len(), 3 + 1 + 3, "two closest hits and a shadow ray");
        {
            let mut t = tree(&mut ops, &mut reused);
            // Answered from the log: the closures would give other answers.
            assert_eq!(t.intersect(&a, 0, || hit(9.0)), hit(1.0));
            assert!(t.occluded(&b, 2.0, 0, 0, || false));
            // A different ray from here: traced, and the log is rewritten from this point.
            assert_eq!(t.intersect(&b, 1, || hit(3.0)), hit(3.0));
        }
        assert_eq!((reused.hits, reused.shadow_rays), (1, 1));
        assert_eq!(ops.len(), 3 + 1 + 3);
        {
            let mut t = tree(&mut ops, &mut reused);
            assert_eq!(t.intersect(&a, 0, || None), hit(1.0));
            assert!(!t.occluded(&b, 2.5, 0, 0, || false), "another t_max is another ray");
            // A shadow ray in a shadow ray's place: the rest of the log still answers.
            assert_eq!(t.intersect(&b, 1, || None), hit(3.0));
        }
        assert_eq!(ops.len(), 3 + 1 + 3, "the shadow op replaced in place");
        let mut t = tree(&mut ops, &mut reused);
        assert_eq!(t.intersect(&a, 0, || None), hit(1.0));
        assert!(!t.occluded(&b, 2.5, 0, 0, || true), "the replaced result is answered");
        assert_eq!(t.intersect(&b, 1, || None), hit(3.0));
    }

    /// A kept value holds while its value epoch is current and none of its materials changed
    /// after it was computed, and re-resolves under the new emissions.
    #[test]
    fn kept_values_follow_their_materials_and_the_emissions() {
        let light = |e: f32| Light::Directional {
            direction: Vec3::NEG_Y,
            irradiance: Vec3::splat(e),
        };
        let mut cache = one_pixel_cache(light(1.0));
        let mut value = Radiance::constant(Vec3::splat(0.5));
        value.add_light(0, Vec3::new(1.0, 2.0, 3.0), Vec3::ONE);
        let value = PrimaryRadiance::unfactored(value);
        let mut row = cache.read_row(0, 0, 1, 1);
        assert_eq!(row.kept_value(0), None, "nothing kept yet");
        {
            let mut t = row.recorder(0).expect("traced");
            t.material(3);
            t.material(67);
            t.keep_value(&value);
        }
        cache.write_row(row);
        // The next render, under another emission.
        cache.generation = 2;
        cache.lights = vec![light(2.0)];
        assert_eq!(
            kept(&cache),
            Some(Vec3::new(2.5, 4.5, 6.5)),
            "re-resolved under the new emission"
        );
        cache.last_change[5] = 2;
        assert!(kept(&cache).is_some(), "another material changed");
        cache.light_epoch = 1;
        assert_eq!(kept(&cache), None, "a light moved, and this tree shaded a surface");
        cache.light_epoch = 0;
        cache.last_change[67 % MATERIAL_BITS] = 2;
        assert_eq!(
            kept(&cache),
            None,
            "its material (bit 3, shared with material 67) changed"
        );
        cache.last_change[3] = 0;
        cache.value_epoch = 2;
        assert_eq!(kept(&cache), None, "another value epoch");
        assert_eq!(cache.reused().pixels, 2);
        cache.value_epoch = 1;
        cache.values = false;
        assert_eq!(kept(&cache), None, "values off");
    }

    /// A cache of one pixel and one directional light, after its first prepare.
    fn one_pixel_cache(light: Light) -> PrimaryCache {
        PrimaryCache {
            width: 1,
            height: 1,
            blocks: vec![Mutex::new(Block {
                logs: vec![Entry::default(); BLOCK * BLOCK],
                values: vec![ValueMeta::default(); BLOCK * BLOCK],
                parts: vec![Vec3::ZERO; BLOCK * BLOCK * parts_per_pixel(1)],
            })],
            epoch: 1,
            values: true,
            per_pixel: parts_per_pixel(1),
            value_epoch: 1,
            generation: 1,
            lights: vec![light],
            albedos: vec![Vec3::ONE; 4],
            last_change: vec![0; MATERIAL_BITS],
            last_albedo_change: vec![0; MATERIAL_BITS],
            recording: true,
            ..PrimaryCache::default()
        }
    }

    /// The pixel's kept value, if it holds.
    fn kept(cache: &PrimaryCache) -> Option<Vec3> {
        let mut row = cache.read_row(0, 0, 1, 1);
        let v = row.kept_value(0);
        assert_eq!(row.recorder(0).is_none(), v.is_some(), "a kept pixel is not traced");
        cache.write_row(row);
        v
    }

    /// Before a counter wraps, every value is forgotten (a wrapped counter could make an old
    /// value look current).
    #[test]
    fn values_are_forgotten_before_a_counter_wraps() {
        let sun = Light::Directional {
            direction: Vec3::NEG_Y,
            irradiance: Vec3::ONE,
        };
        for counter in 0..3 {
            let mut cache = one_pixel_cache(sun);
            let mut row = cache.read_row(0, 0, 1, 1);
            row.recorder(0)
                .expect("traced")
                .keep_value(&PrimaryRadiance::unfactored(Radiance::constant(Vec3::ONE)));
            cache.write_row(row);
            cache.next_generation();
            assert_eq!(kept(&cache), Some(Vec3::ONE), "an ordinary prepare keeps it");
            let near_wrap = [&mut cache.generation, &mut cache.value_epoch, &mut cache.light_epoch];
            *near_wrap.into_iter().nth(counter).expect("counter") = u32::MAX;
            let (values, lights) = (cache.value_epoch, cache.light_epoch);
            cache.next_generation();
            assert_eq!(kept(&cache), None, "counter {counter} at its maximum");
            assert_eq!(cache.generation, 1);
            assert!(cache.value_epoch == 1 && cache.light_epoch == 0, "{values} {lights}");
        }
    }

    /// A factored primary hit's value holds through an edit of its material's albedo, and is
    /// re-resolved with the new albedo, unless the tree shades that material again or the
    /// value was not factored; any other edit of the material re-shades it.
    #[test]
    fn albedo_edits_re_resolve_factored_primary_hits() {
        let sun = Light::Directional {
            direction: Vec3::NEG_Y,
            irradiance: Vec3::splat(2.0),
        };
        let mut rest = Radiance::constant(Vec3::splat(0.5));
        rest.add_light(0, Vec3::new(1.0, 0.0, 0.0), Vec3::ONE);
        let mut diffuse = [0.0; FACTORED_LIGHTS];
        diffuse[0] = 0.25;
        let traced = |factored: bool, materials: &[u32]| {
            let cache = one_pixel_cache(sun);
            let mut row = cache.read_row(0, 0, 1, 1);
            {
                let mut t = row.recorder(0).expect("traced");
                for &m in materials {
                    t.material(m);
                }
                t.keep_value(&PrimaryRadiance {
                    rest,
                    diffuse,
                    albedo: Vec3::ONE,
                    factored,
                });
            }
            cache.write_row(row);
            let mut cache = cache;
            // The next render: material 3's albedo changed.
            cache.generation = 2;
            cache.albedos[3] = Vec3::new(4.0, 8.0, 0.0);
            cache.last_albedo_change[3] = 2;
            cache
        };
        let mut cache = traced(true, &[3, 1]);
        // 0.5 + ((4, 8, 0) * 0.25 + (1, 0, 0)) * 2.
        assert_eq!(kept(&cache), Some(Vec3::new(4.5, 4.5, 0.5)), "re-resolved");
        cache.last_change[3] = 2;
        assert_eq!(kept(&cache), None, "another change to the material");
        let cache = traced(true, &[3, 1, 3]);
        assert_eq!(kept(&cache), None, "the material is also seen in a reflection");
        let cache = traced(false, &[3]);
        assert_eq!(kept(&cache), None, "not factored");
        let mut cache = traced(true, &[1, 3]);
        assert_eq!(kept(&cache), None, "the material is not the primary one");
        cache.last_albedo_change[3] = 0;
        cache.last_albedo_change[1] = 2;
        assert_eq!(
            kept(&cache).map(|v| v.x),
            Some(0.5 + (0.25 + 1.0) * 2.0),
            "the primary material's albedo, which did not change"
        );
    }
}
