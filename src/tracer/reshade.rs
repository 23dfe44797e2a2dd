//! Re-shading from cached hits: each pixel's sample 0 keeps a log of the rays its Whitted tree
//! traced (primary, reflection and refraction closest hits, shadow-ray results), in the order
//! the recursion asks for them. While the geometry snapshot is unchanged, the next render of
//! that sample answers each ray from the log instead of tracing it, as long as the ray asked
//! for is the one logged: after a material or light-colour / intensity edit every ray is the
//! same and only shading is recomputed; after a light move its shadow rays differ and are
//! traced; a material weight edit that changes the tree traces from where it diverges. A camera
//! move changes every primary ray, so nothing is reused (and the log is re-recorded).
//!
//! The image is exactly that of a fresh render: an answer is only given for a ray whose bits
//! (origin, direction, and for shadow rays the distance) hash to the logged ray's 64-bit key
//! at the same position of the same pixel's tree, through the same geometry, and the shading
//! arithmetic is the tracer's own (the log answers [`RayRecorder::intersect`] and
//! [`RayRecorder::occluded`]). Samples after the first are always traced.

use super::integrator::RayRecorder;
use crate::math::Ray;
use crate::scene::{Geometry, Hit, PrimRef, Scene};
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// At most this many rays of one sample's tree are logged (the rest are always traced).
const MAX_LOGGED_RAYS: usize = 24;

/// Images larger than this (1920 x 1080 and a little more) are not cached: a log holds up to
/// `MAX_LOGGED_RAYS` 24-byte entries a pixel (about 190 bytes a pixel on the default scene,
/// 600 at most), so the cache stays under about 1.3 GB at worst. Larger renders trace every
/// ray, as with re-shading off.
pub const MAX_CACHED_PIXELS: u64 = 2_100_000;

/// Whether a render of `scene` may use the cache (its size is within [`MAX_CACHED_PIXELS`]).
pub fn cacheable(scene: &Scene) -> bool {
    scene.settings.width as u64 * scene.settings.height as u64 <= MAX_CACHED_PIXELS
}

/// One logged ray: its key and what it found, 24 bytes.
#[derive(Clone, Copy, Debug)]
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

impl Op {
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

/// 64-bit key of a ray's bits (and a kind word: closest hit, or shadow ray with its `t_max`).
#[inline]
fn ray_key(ray: &Ray, extra: u32) -> u64 {
    let words = [
        ray.o.x.to_bits(),
        ray.o.y.to_bits(),
        ray.o.z.to_bits(),
        ray.d.x.to_bits(),
        ray.d.y.to_bits(),
        ray.d.z.to_bits(),
        extra,
    ];
    let mut h: u64 = 0x243F_6A88_85A3_08D3;
    for w in words {
        h = (h ^ w as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h ^= h >> 29;
    }
    // splitmix64's finaliser.
    h = (h ^ (h >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h = (h ^ (h >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    h ^ (h >> 31)
}

/// Kind word of a closest-hit query (shadow queries use their `t_max` bits, never this: a
/// `t_max` is a positive float, whose bits are below 0x7f80_0001).
const CLOSEST: u32 = u32::MAX;

/// Pixel (x, y)'s log, valid when `epoch` equals the cache's.
#[derive(Clone, Debug, Default)]
struct Entry {
    epoch: u32,
    ops: Vec<Op>,
}

/// Per-pixel logs of sample 0's rays, kept between renders. Rows are locked separately and
/// briefly (to move a span of logs out and back, never while tracing), so render threads
/// share it.
#[derive(Default)]
pub struct PrimaryCache {
    width: u32,
    rows: Vec<Mutex<Vec<Entry>>>,
    epoch: u32,
    geometry: Option<Arc<Geometry>>,
    reused_hits: AtomicU64,
    reused_shadows: AtomicU64,
}

impl PrimaryCache {
    pub fn new() -> Self {
        Self::default()
    }

    /// Prepares the cache for rendering `scene`: keeps the logs if its geometry snapshot is
    /// the one they were recorded through (and the image size is the same), else forgets them
    /// (in O(1), by moving to a new epoch). Returns whether the logs were kept.
    pub fn prepare(&mut self, scene: &Scene) -> bool {
        let (w, h) = (scene.settings.width, scene.settings.height);
        if self.width != w || self.rows.len() != h as usize {
            self.width = w;
            self.rows = (0..h).map(|_| Mutex::new(vec![Entry::default(); w as usize])).collect();
            // Fresh entries carry epoch 0; the cache's starts above it.
            self.epoch = 1;
            self.geometry = None;
        }
        let kept = self.geometry.as_ref().is_some_and(|g| Arc::ptr_eq(g, &scene.geometry));
        if !kept {
            self.next_epoch();
        }
        self.geometry = Some(scene.geometry.clone());
        self.reused_hits.store(0, Ordering::Relaxed);
        self.reused_shadows.store(0, Ordering::Relaxed);
        kept
    }

    /// Forgets everything and frees the logs (re-shading switched off).
    pub fn clear(&mut self) {
        self.rows = Vec::new();
        self.width = 0;
        self.geometry = None;
    }

    fn next_epoch(&mut self) {
        match self.epoch.checked_add(1) {
            Some(e) => self.epoch = e,
            None => {
                // After 4 billion geometry edits, really clear so an old epoch cannot return.
                for row in &self.rows {
                    if let Ok(mut r) = row.lock() {
                        r.fill(Entry::default());
                    }
                }
                self.epoch = 1;
            }
        }
    }

    /// Memory the logs hold, bytes.
    pub fn bytes(&self) -> usize {
        let per_row = |r: &Vec<Entry>| {
            r.iter().map(|e| e.ops.capacity() * size_of::<Op>()).sum::<usize>() + r.len() * size_of::<Entry>()
        };
        self.rows
            .iter()
            .filter_map(|r| r.lock().ok().map(|r| per_row(&r)))
            .sum()
    }

    /// Closest hits and shadow results answered from the logs since [`PrimaryCache::prepare`].
    pub fn reused(&self) -> (u64, u64) {
        (
            self.reused_hits.load(Ordering::Relaxed),
            self.reused_shadows.load(Ordering::Relaxed),
        )
    }

    /// Moves row `y`'s logs at `x0, x0 + stride, ...` below `x1` out of the cache, for one
    /// render thread to trace against without holding the lock; [`PrimaryCache::write_row`]
    /// puts them back.
    pub fn read_row(&self, y: u32, x0: u32, x1: u32, stride: u32) -> RowEntries {
        let stride = stride.max(1);
        let entries = match self.rows.get(y as usize).and_then(|r| r.lock().ok()) {
            Some(mut r) => {
                let end = (x1 as usize).min(r.len());
                r.get_mut(x0 as usize..end)
                    .map(|span| span.iter_mut().step_by(stride as usize).map(std::mem::take).collect())
                    .unwrap_or_default()
            }
            None => Vec::new(),
        };
        RowEntries {
            y,
            x0,
            stride,
            entries,
            epoch: self.epoch,
            reused_hits: 0,
            reused_shadows: 0,
        }
    }

    /// Puts back logs taken with [`PrimaryCache::read_row`] (and updated while tracing).
    pub fn write_row(&self, row: RowEntries) {
        self.reused_hits.fetch_add(row.reused_hits, Ordering::Relaxed);
        self.reused_shadows.fetch_add(row.reused_shadows, Ordering::Relaxed);
        if let Some(mut r) = self.rows.get(row.y as usize).and_then(|r| r.lock().ok()) {
            let (x0, stride) = (row.x0 as usize, row.stride as usize);
            if let Some(dst) = r.get_mut(x0..) {
                for (d, e) in dst.iter_mut().step_by(stride).zip(row.entries) {
                    *d = e;
                }
            }
        }
    }
}

/// A span of one row's logs being traced by one render thread.
pub struct RowEntries {
    y: u32,
    x0: u32,
    stride: u32,
    entries: Vec<Entry>,
    epoch: u32,
    reused_hits: u64,
    reused_shadows: u64,
}

impl RowEntries {
    /// The recorder for pixel `x`'s sample 0 (None if `x` is not in the span).
    pub fn recorder(&mut self, x: u32) -> Option<CachedTree<'_>> {
        let dx = x.checked_sub(self.x0)?;
        if !dx.is_multiple_of(self.stride) {
            return None;
        }
        let entry = self.entries.get_mut((dx / self.stride) as usize)?;
        if entry.epoch != self.epoch {
            entry.ops.clear();
            entry.epoch = self.epoch;
        }
        Some(CachedTree {
            ops: &mut entry.ops,
            cursor: 0,
            diverged: false,
            reused_hits: &mut self.reused_hits,
            reused_shadows: &mut self.reused_shadows,
        })
    }

    /// Closest hits and shadow results answered from the logs in this span so far.
    pub fn reused(&self) -> (u64, u64) {
        (self.reused_hits, self.reused_shadows)
    }
}

/// Answers one sample's rays from its log while they match it, traces (and logs) the rest.
pub struct CachedTree<'a> {
    ops: &'a mut Vec<Op>,
    cursor: usize,
    diverged: bool,
    reused_hits: &'a mut u64,
    reused_shadows: &'a mut u64,
}

impl CachedTree<'_> {
    /// The logged op for `key` at the current position, if the tree has not diverged.
    #[inline]
    fn replay(&mut self, key: u64, shadow: bool) -> Option<Op> {
        if self.diverged {
            return None;
        }
        match self.ops.get(self.cursor) {
            Some(op) if op.key == key => {
                self.cursor += 1;
                Some(*op)
            }
            // Another shadow ray in a shadow ray's place (a light moved): the tree's shape
            // does not depend on shadow results, so the rest of the log still applies; this
            // op is overwritten by `log`.
            Some(op) if shadow && op.is_shadow() => None,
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
        if self.cursor < self.ops.len() {
            self.ops[self.cursor] = op;
            self.cursor += 1;
        } else if self.ops.len() < MAX_LOGGED_RAYS {
            self.ops.push(op);
            self.cursor += 1;
        }
    }
}

impl RayRecorder for CachedTree<'_> {
    const ACTIVE: bool = false;

    #[inline]
    fn intersect(&mut self, ray: &Ray, _depth: u32, trace: impl FnOnce() -> Option<Hit>) -> Option<Hit> {
        let key = ray_key(ray, CLOSEST);
        if let Some(op) = self.replay(key, false) {
            *self.reused_hits += 1;
            return op.hit();
        }
        let hit = trace();
        self.log(Op::from_hit(key, hit));
        hit
    }

    #[inline]
    fn occluded(&mut self, ray: &Ray, t_max: f32, _light: usize, _depth: u32, trace: impl FnOnce() -> bool) -> bool {
        let key = ray_key(ray, t_max.to_bits());
        if let Some(op) = self.replay(key, true) {
            *self.reused_shadows += 1;
            return op.prim == BLOCKED;
        }
        let blocked = trace();
        self.log(Some(Op::shadow(key, blocked)));
        blocked
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
            assert_eq!(Op::from_hit(1, hit).map(|op| op.hit()), Some(hit));
        }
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
        assert_eq!(ray_key(&r, CLOSEST), ray_key(&r, CLOSEST));
        assert_ne!(ray_key(&r, CLOSEST), ray_key(&nudged, CLOSEST));
        assert_ne!(ray_key(&r, CLOSEST), ray_key(&r, 3.0f32.to_bits()));
        assert_ne!(ray_key(&r, 3.0f32.to_bits()), ray_key(&r, 3.5f32.to_bits()));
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
        fn tree<'a>(ops: &'a mut Vec<Op>, rh: &'a mut u64, rs: &'a mut u64) -> CachedTree<'a> {
            CachedTree {
                ops,
                cursor: 0,
                diverged: false,
                reused_hits: rh,
                reused_shadows: rs,
            }
        }
        let mut ops = Vec::new();
        let (mut rh, mut rs) = (0, 0);
        {
            let mut t = tree(&mut ops, &mut rh, &mut rs);
            assert_eq!(t.intersect(&a, 0, || hit(1.0)), hit(1.0));
            assert!(t.occluded(&b, 2.0, 0, 0, || true));
            assert_eq!(t.intersect(&c, 1, || None), None);
        }
        assert_eq!(ops.len(), 3);
        {
            let mut t = tree(&mut ops, &mut rh, &mut rs);
            // Answered from the log: the closures would give other answers.
            assert_eq!(t.intersect(&a, 0, || hit(9.0)), hit(1.0));
            assert!(t.occluded(&b, 2.0, 0, 0, || false));
            // A different ray from here: traced, and the log is rewritten from this point.
            assert_eq!(t.intersect(&b, 1, || hit(3.0)), hit(3.0));
        }
        assert_eq!((rh, rs), (1, 1));
        assert_eq!(ops.len(), 3);
        let mut t = tree(&mut ops, &mut rh, &mut rs);
        assert_eq!(t.intersect(&a, 0, || None), hit(1.0));
        assert!(!t.occluded(&b, 2.5, 0, 0, || false), "another t_max is another ray");
    }
}
