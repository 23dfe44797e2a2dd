//! Rendering passes over tiles: the one code path ([`run_pass`]) that `glint render`, the
//! viewer's worker and the benches run. A tile pass reads the tile's pixels from the film,
//! traces their next samples, and returns the updated pixels; applying results in any order
//! gives the same film because every pixel belongs to exactly one tile and accumulates its
//! samples in index order. A pass in which no pixel reads another ([`pass_in_place`]: the
//! previews and the first sample passes) writes its tiles straight into the film instead,
//! with the same bits and no result buffers to fill and copy.

use super::film::{Film, FilmTile, PixelAccum};
use super::integrator::{NoRecorder, RayRecorder, Skips, Tracer};
use super::reshade::{CachedTree, PrimaryCache};
use super::schedule::{Pass, schedule};
use super::stats::RayCounters;
use super::tiles::{Tile, TileGrid, tile_size_for, tiles_centre_first};
use super::views::{depth_far, view_value};
use crate::math::Ray;
use crate::math::sampling::PixelSampler;
use crate::scene::{RenderSettings, Scene};
use crate::scene_desc::{Integrator, View};
use glam::Vec3;
use rayon::prelude::*;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Options that do not change the image.
#[derive(Clone, Copy, Debug)]
pub struct RenderOptions {
    /// Worker threads; 0 = one per available core.
    pub threads: usize,
    /// Square tiles of this many pixels a side. 64 rather than 32: a tile row is then 3 KB of
    /// contiguous film and cache memory, which streams better, and re-shading from kept values
    /// is bound by that memory traffic (15-20% faster on the `interactive` bench's material
    /// and light-colour rows).
    pub tile_size: u32,
    pub skips: Skips,
    /// Re-shade from the previous render's primary hits when only shading changed
    /// (`tracer::reshade`); the image is the same either way. Default on.
    pub reshade: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            threads: 0,
            tile_size: 64,
            skips: Skips::default(),
            reshade: true,
        }
    }
}

/// A traced tile: its updated pixels and the work it took. A pass only returns the pixels it
/// may have touched: those on the grid of every `stride`-th column and row (in image
/// coordinates, so for a coarse pass exactly its anchor pixels), row-major over that grid;
/// `stride` is 1 for sample passes, which return the whole tile.
#[derive(Clone, Debug)]
pub struct TileResult {
    pub tile: Tile,
    pub pixels: Vec<PixelAccum>,
    pub counters: RayCounters,
    /// Samples traced in this tile by this pass.
    pub samples: u64,
    /// Spacing of the pixel grid `pixels` covers.
    pub stride: u32,
}

impl TileResult {
    /// The pixel grid `pixels` covers.
    pub fn grid(&self) -> TileGrid {
        TileGrid::new(self.tile, self.stride)
    }
}

/// One camera sample: the deterministic (seed, pixel, index) sample point, traced by the
/// scene's integrator (or evaluated as its diagnostic view). The one per-sample entry point
/// every pass, the inspector's totals and the benches go through.
#[inline]
pub fn trace_sample(tracer: &Tracer, x: u32, y: u32, index: u32, c: &mut RayCounters) -> Vec3 {
    trace_sample_rec(tracer, x, y, index, c, &mut NoRecorder)
}

/// [`trace_sample`] with a recorder (re-shading's cache answers the primary hit through it).
#[inline]
pub fn trace_sample_rec<R: RayRecorder>(
    tracer: &Tracer,
    x: u32,
    y: u32,
    index: u32,
    c: &mut RayCounters,
    rec: &mut R,
) -> Vec3 {
    let scene = tracer.scene;
    let (ray, tracer) = camera_sample(tracer, x, y, index);
    if scene.settings.view != View::Shaded {
        c.primary += 1;
        return view_value(scene, scene.settings.view, &ray, depth_far(scene));
    }
    match scene.settings.integrator {
        Integrator::Whitted => tracer.radiance_primary_rec(&ray, c, rec),
        // Path samples are never re-shaded (`reshade::cacheable`), so nothing is recorded.
        Integrator::Path => tracer.radiance_path(&ray, c),
    }
}

/// The camera ray of sample `index` of pixel `(x, y)`, and the tracer keyed to that sample.
#[inline(always)]
fn camera_sample<'a>(tracer: &Tracer<'a>, x: u32, y: u32, index: u32) -> (Ray, Tracer<'a>) {
    let scene = tracer.scene;
    let sample = PixelSampler::new(scene.settings.seed, x, y).sample(index);
    let (u, v) = sample.pixel_offset();
    // A pinhole ignores the lens point: no second sample-point hash for it.
    let lens = if scene.camera.aperture_radius > 0.0 {
        sample.dimension_2d(1)
    } else {
        (0.5, 0.5)
    };
    let ray = scene.camera.generate_ray(x as f32 + u, y as f32 + v, lens);
    let tracer = Tracer { sample, ..*tracer };
    (ray, tracer)
}

/// Whether adaptive sampling has stopped pixel `(x, y)`: it and every pixel within
/// `adaptive_radius` of it have taken `adaptive_min_spp` samples and estimate their error below
/// the threshold. Reads only the film as it was before the pass (a pass that can stop a pixel
/// returns its tiles and writes them once all are traced, [`pass_in_place`]), so the decision,
/// and the image, do not depend on the order tiles finish in.
///
/// Why the neighbourhood: a pixel's own estimate from a few samples can be small by chance
/// (an edge or a thin refracted feature that its first samples all missed or all hit); edges
/// are continuous, so one of the neighbours along it almost always disagrees and keeps it
/// sampling. That makes a low `adaptive_min_spp` safe, and the flat interior, which needs
/// few samples, is where adaptive sampling saves its time.
#[inline]
pub fn converged(s: &RenderSettings, film: &Film, x: u32, y: u32) -> bool {
    if s.adaptive_threshold <= 0.0 {
        return false;
    }
    let alone = |i: usize| stops_alone(s, &film.pixels[i]);
    neighbourhood_stopped((film.width, film.height), s.adaptive_radius, x, y, alone)
}

/// A pixel's own half of [`converged`]: its samples and its error estimate.
#[inline]
fn stops_alone(s: &RenderSettings, p: &PixelAccum) -> bool {
    p.taken >= s.adaptive_min_spp && p.relative_error() < s.adaptive_threshold as f64
}

/// Whether `alone` (by film index) holds for `(x, y)` and every pixel within `r` of it.
#[inline]
fn neighbourhood_stopped((width, height): (u32, u32), r: u32, x: u32, y: u32, alone: impl Fn(usize) -> bool) -> bool {
    let index = |x: u32, y: u32| y as usize * width as usize + x as usize;
    if !alone(index(x, y)) {
        return false;
    }
    let (x0, x1) = (x.saturating_sub(r), (x + r).min(width - 1));
    let (y0, y1) = (y.saturating_sub(r), (y + r).min(height - 1));
    (y0..=y1).all(|qy| (index(x0, qy)..=index(x1, qy)).all(&alone))
}

/// [`converged`] for every pixel of a film, for one pass: each pixel's own test is evaluated
/// once, where testing each pixel from the film repeats every estimate for each of the
/// `(2r+1)^2` neighbourhoods it is in. Same decisions, bit for bit.
pub struct StoppedPixels {
    size: (u32, u32),
    radius: u32,
    alone: Vec<bool>,
}

impl StoppedPixels {
    /// None when adaptive sampling is off. Evaluated in parallel on the current rayon pool.
    pub fn new(s: &RenderSettings, film: &Film) -> Option<Self> {
        (s.adaptive_threshold > 0.0).then(|| Self {
            size: (film.width, film.height),
            radius: s.adaptive_radius,
            alone: film.pixels.par_iter().map(|p| stops_alone(s, p)).collect(),
        })
    }

    /// [`converged`] of pixel `(x, y)` of the film this was made from.
    #[inline]
    pub fn stopped(&self, x: u32, y: u32) -> bool {
        neighbourhood_stopped(self.size, self.radius, x, y, |i| self.alone[i])
    }
}

/// Runs `pass` over `tile`, reading the current pixels from `film`, with each pixel's sample
/// 0 answered from (and recorded into) `cache` when one is given ([`PrimaryCache::prepare`]
/// must have been called for `tracer.scene`). `keep_going` is polled between rows; when it
/// returns false the partial result is dropped (None). A coarse pass visits only its anchor
/// pixels, so its cost is that of the samples it traces. Every sample goes through
/// [`trace_sample_rec`].
pub fn trace_tile(
    tracer: &Tracer,
    film: &Film,
    tile: Tile,
    pass: Pass,
    keep_going: &dyn Fn() -> bool,
    cache: Option<&PrimaryCache>,
) -> Option<TileResult> {
    trace_tile_buffered(tracer, film, tile, pass, keep_going, cache, None)
}

/// [`trace_tile`], with the pass's convergence decisions from `stops` when given (made
/// from `film`).
fn trace_tile_buffered(
    tracer: &Tracer,
    film: &Film,
    tile: Tile,
    pass: Pass,
    keep_going: &dyn Fn() -> bool,
    cache: Option<&PrimaryCache>,
    stops: Option<&StoppedPixels>,
) -> Option<TileResult> {
    let settings = &tracer.scene.settings;
    let stopped = |x: u32, y: u32| match stops {
        Some(m) => m.stopped(x, y),
        None => converged(settings, film, x, y),
    };
    let grid = TileGrid::new(tile, pass.stride());
    let mut pixels = Vec::with_capacity(grid.columns as usize * grid.rows as usize);
    for j in 0..grid.rows {
        let row = film.index(grid.x0, grid.y0 + j * grid.stride);
        pixels.extend((0..grid.columns as usize).map(|i| film.pixels[row + i * grid.stride as usize]));
    }
    let target = |x: u32, y: u32, p: &PixelAccum| match pass {
        Pass::Coarse { .. } => u32::from(p.taken == 0),
        Pass::Samples { target } if p.taken < target && stopped(x, y) => 0,
        Pass::Samples { target } => target,
    };
    let rows = pixels.chunks_mut((grid.columns as usize).max(1));
    let (counters, samples) = trace_grid(tracer, tile, grid, rows, 1, target, keep_going, cache)?;
    Some(TileResult {
        tile,
        pixels,
        counters,
        samples,
        stride: grid.stride,
    })
}

/// Whether `pass` can write its tiles straight into the film while it runs: whether no pixel
/// it traces reads another pixel. A coarse pass reads only its own pixels. A sample pass
/// tests a pixel's neighbourhood for convergence ([`converged`]) only once the pixel has
/// `max(2, adaptive_min_spp)` samples, and a pixel it traces has fewer than its target, so
/// passes up to that target never read a neighbour (the full-resolution pass at 1 spp never
/// does).
pub fn pass_in_place(settings: &RenderSettings, pass: Pass) -> bool {
    match pass {
        Pass::Coarse { .. } => true,
        Pass::Samples { target } => settings.adaptive_threshold <= 0.0 || target <= settings.adaptive_min_spp.max(2),
    }
}

/// [`trace_tile`] for a pass where [`pass_in_place`] holds, writing each pixel into the
/// film (`view`, from [`Film::split_tiles`]) as it goes: no result buffer, and nothing to copy
/// after the pass. The pixels and counts are [`trace_tile`]'s. A stopped tile (None)
/// has its finished rows written, so a stopped pass leaves the film part advanced: good only
/// for a reset.
fn trace_tile_in_place(
    tracer: &Tracer,
    view: &mut FilmTile,
    pass: Pass,
    keep_going: &dyn Fn() -> bool,
    cache: Option<&PrimaryCache>,
) -> Option<(RayCounters, u64)> {
    debug_assert!(pass_in_place(&tracer.scene.settings, pass));
    let (tile, grid) = (view.tile, TileGrid::new(view.tile, pass.stride()));
    // No pixel this pass traces is converged (`pass_in_place`).
    let target = |_: u32, _: u32, p: &PixelAccum| match pass {
        Pass::Coarse { .. } => u32::from(p.taken == 0),
        Pass::Samples { target } => target,
    };
    let rows = view.grid_rows(grid.x0, grid.y0, grid.stride);
    trace_grid(
        tracer,
        tile,
        grid,
        rows,
        grid.stride as usize,
        target,
        keep_going,
        cache,
    )
}

/// Traces a pass over a tile's `grid`: `rows` yields the grid's rows, each starting at the
/// grid's first column with its pixels every `step`-th element, and each pixel is brought to
/// `target(x, y, pixel)` samples. Returns the rays and samples, or None if `keep_going`
/// (polled between rows) stopped it.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn trace_grid<'p>(
    tracer: &Tracer,
    tile: Tile,
    grid: TileGrid,
    rows: impl Iterator<Item = &'p mut [PixelAccum]>,
    step: usize,
    target: impl Fn(u32, u32, &PixelAccum) -> u32,
    keep_going: &dyn Fn() -> bool,
    cache: Option<&PrimaryCache>,
) -> Option<(RayCounters, u64)> {
    let (mut counters, mut samples) = (RayCounters::default(), 0u64);
    for (j, row) in rows.enumerate() {
        if !keep_going() {
            return None;
        }
        let y = grid.y0 + j as u32 * grid.stride;
        let pixels = (grid.x0..)
            .step_by(grid.stride as usize)
            .zip(row.iter_mut().step_by(step));
        let row_at = (y, grid.x0, tile.x1, grid.stride);
        samples += trace_grid_row(tracer, row_at, pixels, |x, p| target(x, y, p), cache, &mut counters);
    }
    Some((counters, samples))
}

/// Brings the pixels of one row of a pass's grid (`(y, first x, tile's right edge, stride)`),
/// given with their x, to `target(x, pixel)` samples each; sample 0 answered from and recorded into
/// `cache` (while it records). Returns the samples taken.
#[inline(always)]
fn trace_grid_row<'p>(
    tracer: &Tracer,
    (y, x0, x1, stride): (u32, u32, u32, u32),
    pixels: impl Iterator<Item = (u32, &'p mut PixelAccum)>,
    target: impl Fn(u32, &PixelAccum) -> u32,
    cache: Option<&PrimaryCache>,
    counters: &mut RayCounters,
) -> u64 {
    // A render that defers recording (its camera moved) runs as without the cache.
    let cache = cache.filter(|c| c.is_recording());
    let mut cached = cache.map(|c| c.read_row(y, x0, x1, stride));
    let mut samples = 0u64;
    for (x, p) in pixels {
        let target = target(x, p);
        while p.taken < target {
            let kept = match cached.as_mut() {
                Some(c) if p.taken == 0 => c.kept_value(x),
                _ => None,
            };
            let l = match (kept, cached.as_mut().and_then(|c| c.recorder(x))) {
                (Some(l), _) => l,
                (None, Some(mut rec)) if p.taken == 0 => trace_sample0_recorded(tracer, x, y, counters, &mut rec),
                _ => trace_sample(tracer, x, y, p.taken, counters),
            };
            p.taken += 1;
            samples += 1;
            if l.is_finite() {
                p.add(l);
            } else {
                counters.nonfinite_samples += 1;
            }
        }
    }
    // Counters count the rays the tracer evaluated, answered from the logs or not
    // (`PrimaryCache::reused` says how many were, and how many pixels evaluated none).
    if let (Some(c), Some(entries)) = (cache, cached) {
        c.write_row(entries);
    }
    samples
}

/// Sample 0 of pixel `(x, y)` through the cache's recorder, which answers its rays from the
/// log where they match, logs the rest and keeps the value.
#[inline]
fn trace_sample0_recorded(tracer: &Tracer, x: u32, y: u32, c: &mut RayCounters, rec: &mut CachedTree) -> Vec3 {
    if rec.keeps_values() {
        // A shaded view: the value before the lights' emissions, whose `resolve` is
        // `trace_sample_rec`'s value bit for bit.
        let (ray, tracer) = camera_sample(tracer, x, y, 0);
        let parts = tracer.radiance_primary_parts(&ray, c, rec);
        rec.keep_value(&parts);
        parts.resolve(&tracer.scene.lights)
    } else {
        trace_sample_rec(tracer, x, y, 0, c, rec)
    }
}

/// The record pass over `tile`: sample 0 of each of its pixels traced into `cache` (logs and
/// values, answered from the logs where they still match), with no film: what an idle viewer
/// runs after a render that deferred recording ([`PrimaryCache::recording_deferred`]; call
/// [`PrimaryCache::resume_recording`] first), so that the next material or light edit
/// re-shades from it. Each row is recorded whole or not at all; `keep_going` is polled
/// between rows, and a stopped pass leaves the rest to be traced (and recorded) by the next
/// render. Returns the rays evaluated, or None if stopped.
pub fn record_tile(
    tracer: &Tracer,
    tile: Tile,
    keep_going: &dyn Fn() -> bool,
    cache: &PrimaryCache,
) -> Option<RayCounters> {
    let mut counters = RayCounters::default();
    if !cache.is_recording() {
        return Some(counters);
    }
    for y in tile.y0..tile.y1 {
        if !keep_going() {
            return None;
        }
        let mut row = cache.read_row(y, tile.x0, tile.x1, 1);
        for x in tile.x0..tile.x1 {
            if row.kept_value(x).is_some() {
                continue;
            }
            if let Some(mut rec) = row.recorder(x) {
                trace_sample0_recorded(tracer, x, y, &mut counters, &mut rec);
            }
        }
        cache.write_row(row);
    }
    Some(counters)
}

/// The record pass over `tiles`, one task a tile on the current rayon pool
/// ([`record_tile`] each); whether it ran to the end (`keep_going` stops it between rows).
pub fn record_pass(
    tracer: &Tracer,
    tiles: &[Tile],
    keep_going: &(dyn Fn() -> bool + Sync),
    cache: &PrimaryCache,
) -> bool {
    tiles
        .par_iter()
        .with_max_len(1)
        .all(|&t| record_tile(tracer, t, keep_going, cache).is_some())
}

/// Writes a traced tile back into the film.
pub fn apply_tile(film: &mut Film, r: &TileResult) {
    let g = r.grid();
    let (cols, stride) = (g.columns as usize, g.stride as usize);
    if cols == 0 {
        return;
    }
    for j in 0..g.rows {
        let start = film.index(g.x0, g.y0 + j * g.stride);
        let src = &r.pixels[j as usize * cols..(j as usize + 1) * cols];
        if stride == 1 {
            film.pixels[start..start + cols].copy_from_slice(src);
        } else {
            for (i, p) in src.iter().enumerate() {
                film.pixels[start + i * stride] = *p;
            }
        }
    }
}

/// A tile of a pass that has just finished, as [`run_pass`] shows it (from its render thread,
/// while other tiles still run): its pixels as the film holds them once the pass is done.
pub struct FinishedTile<'a> {
    pub tile: Tile,
    /// The spacing of the pass's grid: its block for a coarse pass, 1 for a sample pass.
    pub stride: u32,
    /// Samples traced in this tile by this pass.
    pub samples: u64,
    pixels: TilePixels<'a>,
}

enum TilePixels<'a> {
    /// Written into the film.
    Film(&'a FilmTile<'a>),
    /// A result buffer's grid over the film the pass read.
    Result {
        film: &'a Film,
        result: &'a TileResult,
        grid: TileGrid,
    },
}

impl<'a> FinishedTile<'a> {
    /// A tile traced into `result` from `film` (the film its pass read).
    pub fn from_result(film: &'a Film, result: &'a TileResult) -> Self {
        Self {
            tile: result.tile,
            stride: result.stride,
            samples: result.samples,
            pixels: TilePixels::Result {
                film,
                result,
                grid: result.grid(),
            },
        }
    }

    /// Pixel `(x, y)` (image coordinates, inside the tile) after the pass.
    #[inline]
    pub fn pixel(&self, x: u32, y: u32) -> &PixelAccum {
        match &self.pixels {
            TilePixels::Film(view) => view.pixel(x, y),
            TilePixels::Result { film, result, grid } => match grid.index(x, y) {
                Some(i) => &result.pixels[i],
                None => film.pixel(x, y),
            },
        }
    }
}

/// How a pass over the tiles ended.
#[derive(Debug)]
pub enum PassEnd {
    /// Every tile finished, and the film holds the pass.
    Done,
    /// `keep_going` or the observer stopped it. A pass that writes in place
    /// ([`pass_in_place`]) leaves the film part advanced, good only for a reset; any other
    /// leaves it as it was.
    Stopped,
    /// A tile panicked (this is the payload) and the other tiles were stopped; the film as
    /// for `Stopped`.
    Panicked(Box<dyn std::any::Any + Send>),
}

/// What [`run_pass`] did: how it ended, and the rays and samples of the tiles that finished.
#[derive(Debug)]
pub struct PassReport {
    pub end: PassEnd,
    pub counters: RayCounters,
    pub samples: u64,
}

/// Runs `pass` over `tiles` into `film` on the current rayon pool, one task a tile: the centre
/// tiles come first and are often the costly ones, and a default split would hand a quarter of
/// the list to one thread to run in order. Where [`pass_in_place`] holds, tiles write into the
/// film as they go; otherwise each returns a [`TileResult`] traced
/// from the film as it was before the pass, and the results are applied once all are in.
/// Either way the film ends with the same bits. `on_tile` sees each tile as it finishes;
/// returning false stops the pass, as `keep_going` does (polled between tiles and rows). A
/// tile that panics stops the others.
pub fn run_pass(
    tracer: &Tracer,
    film: &mut Film,
    tiles: &[Tile],
    pass: Pass,
    keep_going: &(dyn Fn() -> bool + Sync),
    cache: Option<&PrimaryCache>,
    on_tile: &(dyn Fn(&FinishedTile) -> bool + Sync),
) -> PassReport {
    let stopped = AtomicBool::new(false);
    let panicked: Mutex<Option<Box<dyn std::any::Any + Send>>> = Mutex::new(None);
    let go = || !stopped.load(Ordering::Relaxed) && keep_going();
    // One tile's work; a panic is kept (the first one) and stops the other tiles.
    let guarded = |work: &mut dyn FnMut() -> Option<(RayCounters, u64)>| {
        if !go() {
            return None;
        }
        match catch_unwind(AssertUnwindSafe(work)) {
            Ok(done) => done,
            Err(payload) => {
                if let Ok(mut slot) = panicked.lock() {
                    slot.get_or_insert(payload);
                }
                stopped.store(true, Ordering::Relaxed);
                None
            }
        }
    };
    let shown = |t: &FinishedTile| {
        if !on_tile(t) {
            stopped.store(true, Ordering::Relaxed);
        }
    };
    let finished: Vec<Option<(RayCounters, u64)>> = if pass_in_place(&tracer.scene.settings, pass) {
        let mut views = film.split_tiles(tiles);
        views
            .par_iter_mut()
            .with_max_len(1)
            .map(|view| {
                guarded(&mut || {
                    let (counters, samples) = trace_tile_in_place(tracer, view, pass, &go, cache)?;
                    shown(&FinishedTile {
                        tile: view.tile,
                        stride: pass.stride(),
                        samples,
                        pixels: TilePixels::Film(view),
                    });
                    Some((counters, samples))
                })
            })
            .collect()
    } else {
        let film_before = &*film;
        let stops = StoppedPixels::new(&tracer.scene.settings, film_before);
        let results: Vec<Option<TileResult>> = tiles
            .par_iter()
            .with_max_len(1)
            .map(|&tile| {
                let mut result = None;
                guarded(&mut || {
                    let r = trace_tile_buffered(tracer, film_before, tile, pass, &go, cache, stops.as_ref())?;
                    shown(&FinishedTile::from_result(film_before, &r));
                    let done = (r.counters, r.samples);
                    result = Some(r);
                    Some(done)
                })?;
                result
            })
            .collect();
        if !stopped.load(Ordering::Relaxed) && results.iter().all(Option::is_some) {
            for r in results.iter().flatten() {
                apply_tile(film, r);
            }
        }
        results
            .iter()
            .map(|r| r.as_ref().map(|r| (r.counters, r.samples)))
            .collect()
    };
    let mut report = PassReport {
        end: PassEnd::Done,
        counters: RayCounters::default(),
        samples: 0,
    };
    for (counters, samples) in finished.iter().flatten() {
        report.counters.add(counters);
        report.samples += samples;
    }
    report.end = match panicked.into_inner().ok().flatten() {
        Some(payload) => PassEnd::Panicked(payload),
        None if stopped.into_inner() || finished.iter().any(Option::is_none) => PassEnd::Stopped,
        None => PassEnd::Done,
    };
    report
}

/// The result of a headless render.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    pub film: Film,
    pub counters: RayCounters,
    /// Wall-clock seconds spent tracing.
    pub seconds: f64,
    pub threads: usize,
}

/// A rayon pool with `threads` threads (0 = all cores).
pub fn thread_pool(threads: usize) -> rayon::ThreadPool {
    let n = if threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        threads
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .thread_name(|i| format!("glint-render-{i}"))
        .build()
        .unwrap_or_else(|_| {
            // Thread creation failed (resource limits): one thread still renders correctly.
            rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .expect("a one-thread pool")
        })
}

/// Renders the whole image to `scene.settings.spp` samples per pixel. `progress` receives the
/// fraction of sample work done, from render threads.
pub fn render_image(scene: &Scene, opts: &RenderOptions, progress: &(dyn Fn(f64) + Sync)) -> RenderOutput {
    let pool = thread_pool(opts.threads);
    let tracer = Tracer {
        scene,
        skips: opts.skips,
        sample: Default::default(),
    };
    let (w, h) = (scene.settings.width, scene.settings.height);
    let mut film = Film::new(w, h);
    let tiles = tiles_centre_first(w, h, tile_size_for(w, h, opts.tile_size, pool.current_num_threads()));
    let total_work = (w as u64 * h as u64 * scene.settings.spp as u64).max(1) as f64;
    let done = AtomicU64::new(0);
    let mut counters = RayCounters::default();
    let start = std::time::Instant::now();
    for pass in schedule(scene.settings.spp, false) {
        let report = pool.install(|| {
            let on_tile = |t: &FinishedTile| {
                let d = done.fetch_add(t.samples, Ordering::Relaxed) + t.samples;
                progress(d as f64 / total_work);
                true
            };
            run_pass(&tracer, &mut film, &tiles, pass, &|| true, None, &on_tile)
        });
        if let PassEnd::Panicked(payload) = report.end {
            std::panic::resume_unwind(payload);
        }
        counters.add(&report.counters);
    }
    RenderOutput {
        film,
        counters,
        seconds: start.elapsed().as_secs_f64(),
        threads: pool.current_num_threads(),
    }
}
