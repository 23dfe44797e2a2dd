//! Re-shading from cached primary hits: each pixel's sample 0 remembers its primary ray's
//! closest hit and, per light, whether the shadow ray from that hit was blocked. When the next
//! scene differs only in shading (materials, light colours or intensities), sample 0 is shaded
//! from those instead of being traced again; when only lights moved, the hits are still reused
//! and the shadow rays traced again. Reflection and refraction branches are always traced.
//!
//! The image is exactly that of a fresh render: the cached values are what the tracer would
//! compute for the same ray through the same geometry, and the shading arithmetic is the
//! tracer's own (the cache answers [`RayRecorder::intersect`] / [`RayRecorder::occluded`]).
//! It does not cache secondary rays or samples after the first.

use super::integrator::RayRecorder;
use crate::scene::{Geometry, Hit, Light, Scene};
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// Shadow results of one hit, for the first 32 lights.
#[derive(Clone, Copy, Debug, Default)]
struct ShadowBits {
    known: u32,
    occluded: u32,
}

/// What pixel (x, y)'s sample 0 left. Valid when its tags equal the cache's epochs.
#[derive(Clone, Copy, Debug, Default)]
struct Entry {
    hit_tag: u32,
    shadow_tag: u32,
    hit: Option<Hit>,
    shadow: ShadowBits,
}

/// What the cached values depend on, besides materials and light colours.
#[derive(Clone)]
struct Key {
    geometry: Arc<Geometry>,
    camera: crate::scene::Camera,
    width: u32,
    height: u32,
    seed: u64,
    object_smooth: Vec<bool>,
    object_terminator_fix: Vec<bool>,
    /// The lights with their intensities zeroed: positions, directions and extents.
    lights: Vec<Light>,
}

impl Key {
    fn of(scene: &Scene) -> Self {
        Self {
            geometry: scene.geometry.clone(),
            camera: scene.camera,
            width: scene.settings.width,
            height: scene.settings.height,
            seed: scene.settings.seed,
            object_smooth: scene.object_smooth.clone(),
            object_terminator_fix: scene.object_terminator_fix.clone(),
            lights: scene.lights.iter().map(light_geometry).collect(),
        }
    }

    /// Primary rays hit the same surfaces: same geometry snapshot, camera and sample points.
    fn same_hits(&self, other: &Key) -> bool {
        Arc::ptr_eq(&self.geometry, &other.geometry)
            && self.camera == other.camera
            && (self.width, self.height, self.seed) == (other.width, other.height, other.seed)
    }

    /// Shadow rays from those hits are the same rays: same normals and lights' positions.
    fn same_shadow_rays(&self, other: &Key) -> bool {
        self.same_hits(other)
            && self.object_smooth == other.object_smooth
            && self.object_terminator_fix == other.object_terminator_fix
            && self.lights == other.lights
    }
}

/// How much of the previous scene's primary work a new scene can reuse.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reuse {
    /// Nothing (first scene, camera or geometry changed, or re-shading off).
    Nothing,
    /// Primary hits; shadow rays are traced again (a light moved, or shading normals changed).
    Hits,
    /// Primary hits and their shadow rays (a shading-only edit).
    HitsAndShadows,
}

/// Per-pixel cache of sample 0's primary hit and shadow results, kept between renders.
/// Rows are locked separately (briefly, never while tracing), so render threads share it.
#[derive(Default)]
pub struct PrimaryCache {
    width: u32,
    rows: Vec<Mutex<Vec<Entry>>>,
    hit_epoch: u32,
    shadow_epoch: u32,
    key: Option<Key>,
    reused_hits: AtomicU64,
    reused_shadows: AtomicU64,
}

impl PrimaryCache {
    pub fn new() -> Self {
        Self::default()
    }

    /// Prepares the cache for rendering `scene`: keeps what stays valid, forgets the rest
    /// (in O(1), by moving to a new epoch), and says what will be reused.
    pub fn prepare(&mut self, scene: &Scene) -> Reuse {
        let key = Key::of(scene);
        let (w, h) = (scene.settings.width, scene.settings.height);
        if self.width != w || self.rows.len() != h as usize {
            self.width = w;
            self.rows = (0..h).map(|_| Mutex::new(vec![Entry::default(); w as usize])).collect();
            // Fresh entries carry tag 0; epochs start above it.
            self.hit_epoch = 1;
            self.shadow_epoch = 1;
            self.key = None;
        }
        let reuse = match &self.key {
            Some(k) if k.same_shadow_rays(&key) => Reuse::HitsAndShadows,
            Some(k) if k.same_hits(&key) => Reuse::Hits,
            _ => Reuse::Nothing,
        };
        if reuse == Reuse::Nothing {
            self.hit_epoch = self.next_epoch(self.hit_epoch);
        }
        if reuse != Reuse::HitsAndShadows {
            self.shadow_epoch = self.next_epoch(self.shadow_epoch);
        }
        self.key = Some(key);
        self.reused_hits.store(0, Ordering::Relaxed);
        self.reused_shadows.store(0, Ordering::Relaxed);
        reuse
    }

    /// Forgets everything (re-shading switched off: the next scene must not trust entries
    /// written while the cache was not kept up to date).
    pub fn clear(&mut self) {
        self.key = None;
    }

    fn next_epoch(&mut self, epoch: u32) -> u32 {
        match epoch.checked_add(1) {
            Some(e) => e,
            None => {
                // After 4 billion edits, really clear so an old tag cannot come back to life.
                for row in &self.rows {
                    if let Ok(mut r) = row.lock() {
                        r.fill(Entry::default());
                    }
                }
                self.hit_epoch = 1;
                self.shadow_epoch = 1;
                2
            }
        }
    }

    /// Primary hits and shadow results answered from the cache since [`PrimaryCache::prepare`].
    pub fn reused(&self) -> (u64, u64) {
        (
            self.reused_hits.load(Ordering::Relaxed),
            self.reused_shadows.load(Ordering::Relaxed),
        )
    }

    /// A copy of row `y`'s entries at `x0, x0 + stride, ...` below `x1` (to trace against,
    /// without holding the lock).
    pub fn read_row(&self, y: u32, x0: u32, x1: u32, stride: u32) -> RowEntries {
        let stride = stride.max(1);
        let entries = match self.rows.get(y as usize).and_then(|r| r.lock().ok()) {
            Some(r) => r
                .get(x0 as usize..(x1 as usize).min(r.len()))
                .map(|span| span.iter().step_by(stride as usize).copied().collect())
                .unwrap_or_default(),
            None => Vec::new(),
        };
        RowEntries {
            y,
            x0,
            stride,
            entries,
            hit_epoch: self.hit_epoch,
            shadow_epoch: self.shadow_epoch,
            reused_hits: 0,
            reused_shadows: 0,
        }
    }

    /// Stores entries read with [`PrimaryCache::read_row`] and updated while tracing.
    pub fn write_row(&self, row: RowEntries) {
        self.reused_hits.fetch_add(row.reused_hits, Ordering::Relaxed);
        self.reused_shadows.fetch_add(row.reused_shadows, Ordering::Relaxed);
        if let Some(mut r) = self.rows.get(row.y as usize).and_then(|r| r.lock().ok()) {
            let (x0, stride) = (row.x0 as usize, row.stride as usize);
            if let Some(dst) = r.get_mut(x0..) {
                for (d, e) in dst.iter_mut().step_by(stride).zip(&row.entries) {
                    *d = *e;
                }
            }
        }
    }
}

/// A span of one row's entries being traced by one render thread.
pub struct RowEntries {
    y: u32,
    x0: u32,
    stride: u32,
    entries: Vec<Entry>,
    hit_epoch: u32,
    shadow_epoch: u32,
    reused_hits: u64,
    reused_shadows: u64,
}

impl RowEntries {
    /// The recorder for pixel `x`'s sample 0 (None if `x` is outside the span).
    pub fn recorder(&mut self, x: u32) -> Option<CachedPrimary<'_>> {
        let dx = x.checked_sub(self.x0)?;
        if !dx.is_multiple_of(self.stride) {
            return None;
        }
        let i = (dx / self.stride) as usize;
        let entry = self.entries.get_mut(i)?;
        Some(CachedPrimary {
            entry,
            hit_epoch: self.hit_epoch,
            shadow_epoch: self.shadow_epoch,
            reused_hits: &mut self.reused_hits,
            reused_shadows: &mut self.reused_shadows,
        })
    }
}

impl RowEntries {
    /// Primary hits and shadow results answered from the cache in this span so far.
    pub fn reused(&self) -> (u64, u64) {
        (self.reused_hits, self.reused_shadows)
    }
}

/// Answers the primary ray of one sample 0 (depth 0) and its shadow rays from the cache, and
/// remembers what had to be traced. Deeper rays are always traced.
pub struct CachedPrimary<'a> {
    entry: &'a mut Entry,
    hit_epoch: u32,
    shadow_epoch: u32,
    reused_hits: &'a mut u64,
    reused_shadows: &'a mut u64,
}

impl RayRecorder for CachedPrimary<'_> {
    const ACTIVE: bool = false;

    #[inline]
    fn intersect(&mut self, depth: u32, trace: impl FnOnce() -> Option<Hit>) -> Option<Hit> {
        if depth != 0 {
            return trace();
        }
        if self.entry.hit_tag == self.hit_epoch {
            *self.reused_hits += 1;
            return self.entry.hit;
        }
        let hit = trace();
        self.entry.hit = hit;
        self.entry.hit_tag = self.hit_epoch;
        // Shadow results belong to the hit they were traced from.
        self.entry.shadow = ShadowBits::default();
        self.entry.shadow_tag = self.shadow_epoch;
        hit
    }

    #[inline]
    fn occluded(&mut self, depth: u32, light: usize, trace: impl FnOnce() -> bool) -> bool {
        let bit = match u32::try_from(light).ok().and_then(|l| 1u32.checked_shl(l)) {
            Some(bit) if depth == 0 => bit,
            _ => return trace(),
        };
        let e = &mut *self.entry;
        if e.shadow_tag != self.shadow_epoch {
            e.shadow = ShadowBits::default();
            e.shadow_tag = self.shadow_epoch;
        }
        if e.shadow.known & bit != 0 {
            *self.reused_shadows += 1;
            return e.shadow.occluded & bit != 0;
        }
        let blocked = trace();
        e.shadow.known |= bit;
        if blocked {
            e.shadow.occluded |= bit;
        }
        blocked
    }
}

/// `light` with its intensity zeroed: what shadow rays toward it depend on.
fn light_geometry(light: &Light) -> Light {
    let mut l = *light;
    match &mut l {
        Light::Point { intensity, .. } | Light::Sphere { intensity, .. } | Light::Quad { intensity, .. } => {
            *intensity = glam::Vec3::ZERO
        }
        Light::Directional { irradiance, .. } => *irradiance = glam::Vec3::ZERO,
    }
    l
}
