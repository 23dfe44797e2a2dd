//! The cache's memory: square blocks of per-pixel logs and kept values, each under its own
//! lock, and the row spans render threads borrow from them.

use super::log::Entry;
use super::recorder::Fresh;
use super::{MATERIAL_BITS, PrimaryCache, Reuse};
use crate::tracer::radiance::{FACTORED_LIGHTS, resolve_primary};
use glam::Vec3;
use std::sync::atomic::Ordering;

/// Pixel (x, y)'s kept sample-0 value: its parts (in its block's `parts`: the base, the rest
/// per light, and the primary hit's diffuse term per light packed three to a `Vec3`; see
/// [`PrimaryRadiance`]) hold when `epoch` equals the cache's `value_epoch` (0: never), no
/// material in `materials` changed after `stamp` (but for the albedo of a factored primary
/// material that the tree shades nowhere else), and, if its tree shaded anything (so read
/// the lights), `light_epoch` is the cache's. 32 bytes: the counters are 32-bit (the cache
/// forgets its values before one would wrap).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct ValueMeta {
    pub(super) epoch: u32,
    pub(super) light_epoch: u32,
    pub(super) stamp: u32,
    /// The primary hit's material when its diffuse term is factored, else [`NO_PRIMARY`].
    pub(super) primary: u32,
    /// Bit `i % 64` for each material `i` the tree shaded.
    pub(super) materials: u64,
    /// The same for the hits after the primary one.
    pub(super) secondary: u64,
}

pub(super) const NO_PRIMARY: u32 = u32::MAX;

/// Parts a pixel's value takes with `lights` factored lights: the base, one per light, and
/// the diffuse terms three to a `Vec3`.
pub(super) fn parts_per_pixel(lights: usize) -> usize {
    1 + lights + lights.div_ceil(3)
}

/// The cache is kept in square blocks of this many pixels a side, each under its own lock.
pub(super) const BLOCK: usize = 64;

/// One `BLOCK` x `BLOCK` block of the image, row by row: the logs, and the values laid out
/// contiguously (`per_pixel` parts a pixel). A tile of the same size then reads one
/// contiguous run of memory, which the hardware prefetcher follows; with one row of the
/// image per lock a tile read 64 short runs (the light-colour edit's full-resolution pass is
/// a pass over this memory and the film).
#[derive(Default)]
pub(super) struct Block {
    pub(super) logs: Vec<Entry>,
    pub(super) values: Vec<ValueMeta>,
    pub(super) parts: Vec<Vec3>,
}

impl PrimaryCache {
    /// Whether a kept value still holds.
    #[inline]
    pub(super) fn holds(&self, v: &ValueMeta) -> bool {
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
    pub(super) fn resolve(&self, v: &ValueMeta, parts: &[Vec3]) -> Vec3 {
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
pub(super) struct BlockWalk<'a> {
    pub(super) cache: &'a PrimaryCache,
    pub(super) y: usize,
    pub(super) held: Option<(usize, std::sync::MutexGuard<'a, Block>)>,
}

impl<'a> BlockWalk<'a> {
    pub(super) fn new(cache: &'a PrimaryCache, y: u32) -> Self {
        Self {
            cache,
            y: y as usize,
            held: None,
        }
    }

    /// Pixel `x`'s block and its index there (None outside the image or if the lock is
    /// poisoned).
    #[inline(always)]
    pub(super) fn at(&mut self, x: usize) -> Option<(&mut Block, usize)> {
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
    pub(super) fn lock(&mut self, block: usize) -> Option<()> {
        // Released before the next is taken.
        self.held = None;
        self.held = Some((block, self.cache.blocks.get(block)?.lock().ok()?));
        Some(())
    }
}

/// A span of one row's pixels being traced by one render thread.
pub struct RowEntries {
    pub(super) y: u32,
    pub(super) x0: u32,
    pub(super) stride: u32,
    pub(super) entries: Vec<Entry>,
    /// Per pixel of the span: its kept value, if it holds (then its log stays in the cache).
    pub(super) kept: Vec<Option<Vec3>>,
    /// Values traced in the span, to keep, and their parts, `per_pixel` each.
    pub(super) fresh: Vec<Fresh>,
    pub(super) fresh_parts: Vec<Vec3>,
    pub(super) per_pixel: usize,
    pub(super) lights: usize,
    pub(super) epoch: u32,
    pub(super) values: bool,
    pub(super) reused: Reuse,
}

impl RowEntries {
    /// Index in the span of pixel `x`.
    #[inline]
    pub(super) fn index(&self, x: u32) -> Option<usize> {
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
}
