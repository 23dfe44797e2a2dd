//! The background render worker: receives jobs (an immutable scene snapshot, options and a
//! generation number) over a bounded channel, runs the progressive schedule tile by tile on a
//! rayon pool, and streams tile and status events back. It knows nothing of the GUI: it wakes
//! its client through a callback. It never holds a lock while rendering.
//!
//! Cancellation: the client bumps the shared generation before sending a job; render threads
//! compare it between tiles and rows (`trace_tile`'s `keep_going`) and drop stale work, so an
//! edit never waits for the tracer. A panic in a render thread becomes [`WorkerEvent::Error`].
//! When a job has converged the worker blocks on its channel (no CPU use), after one record
//! pass if the job's render deferred recording the cache (its camera moved:
//! `tracer::reshade`), and says so with [`WorkerEvent::Idle`].
//!
//! The worker keeps its film, its thread pool and a [`PrimaryCache`] between jobs: after an
//! edit that leaves the geometry snapshot alone, each pixel's sample 0 is re-shaded from the
//! previous job's logged rays where they still apply (`tracer::reshade`;
//! `RenderOptions::reshade`).

use super::film::Film;
use super::integrator::Tracer;
use super::render::{FinishedTile, PassEnd, RenderOptions, record_pass, run_pass, thread_pool};
use super::reshade::PrimaryCache;
use super::schedule::{Pass, finer_previews_pay, schedule};
use super::stats::RayCounters;
use super::tiles::{COARSE_TILE_FACTOR, Tile, TileGrid, aligned_tile_size, anchor_fallback, tiles_centre_first};
use crate::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TryRecvError, TrySendError, sync_channel};
use std::time::{Duration, Instant};

/// Capacity of the job channel; a full channel keeps the newest job pending on the client.
const JOB_CHANNEL: usize = 4;
/// Capacity of the event channel. Render threads block when it is full, which bounds the
/// worker's memory whatever the client does; stale generations are never queued.
const EVENT_CHANNEL: usize = 512;

/// How much of the schedule a job runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JobScope {
    /// Coarse previews, full resolution, then sample passes up to the scene's spp.
    Full,
    /// Coarse previews only, from 1/16 down to `finest_block` (16, 8, 4 or 2): used while the
    /// camera is being dragged, so interaction stays fluid.
    PreviewOnly { finest_block: u32 },
}

/// One render request.
#[derive(Clone)]
pub struct Job {
    pub scene: Arc<Scene>,
    pub options: RenderOptions,
    pub generation: u64,
    pub scope: JobScope,
}

/// Progress of the current generation.
#[derive(Clone, Debug, PartialEq)]
pub struct WorkerStatus {
    pub generation: u64,
    /// The pass running (or last finished).
    pub pass: Pass,
    /// Index of `pass` in the job's schedule, and the schedule's length.
    pub pass_index: usize,
    pub pass_count: usize,
    /// Samples per pixel every pixel has reached (0 during the coarse previews).
    pub spp_reached: u32,
    /// The scene's target spp.
    pub spp_target: u32,
    /// Seconds since the generation started.
    pub elapsed_s: f64,
    /// Seconds the last finished pass took.
    pub last_pass_s: f64,
    /// Millions of rays per second over the generation so far.
    pub mrays_per_s: f64,
    pub counters: RayCounters,
    /// With adaptive sampling, after a sample pass: (pixels adaptive sampling stopped short of
    /// the pass's spp, all pixels). `None` otherwise.
    pub pixels_stopped: Option<(u64, u64)>,
    /// The target spp is reached (or, for a preview job, its last preview is done).
    pub converged: bool,
}

/// What the worker reports.
#[derive(Clone, Debug)]
pub enum WorkerEvent {
    /// A generation started rendering an image of this size.
    Started {
        generation: u64,
        width: u32,
        height: u32,
        /// Tiles per full-resolution or sample pass (coarse previews use fewer, larger ones),
        /// and passes in the job's schedule (for progress bars).
        tiles: usize,
        passes: usize,
    },
    /// A finished tile: linear display values (exposure not applied) at the pass's resolution.
    Tile {
        generation: u64,
        /// Index of the pass in the job's schedule.
        pass_index: usize,
        tile: Tile,
        /// Side in pixels of the square blocks `pixels` holds one value each for: the block of
        /// a coarse preview (every pixel of a block shows its anchor's value), 1 for
        /// full-resolution and sample passes. `tile.x0` and `tile.y0` are multiples of it;
        /// blocks at the tile's right and bottom edges are clipped to it.
        stride: u32,
        /// One value per block of [`tile_blocks`](super::tiles::tile_blocks)`(tile, stride)`, in its order (row-major);
        /// for `stride` 1 one per pixel, row-major within `tile`. [`expand_tile`](super::tiles::expand_tile) gives one
        /// value per pixel whatever the stride.
        pixels: Vec<Vec3>,
    },
    Status(WorkerStatus),
    /// The render of `generation` failed (a panic in a render thread); the worker waits for
    /// the next job.
    Error {
        generation: u64,
        message: String,
    },
    /// Everything for `generation` is done, the record pass after a camera move included
    /// (after its last [`WorkerStatus`], which has `converged`): the worker uses no CPU until
    /// the next job. Not sent for a job a newer one replaced.
    Idle {
        generation: u64,
    },
}

impl WorkerEvent {
    pub fn generation(&self) -> u64 {
        match self {
            WorkerEvent::Started { generation, .. }
            | WorkerEvent::Tile { generation, .. }
            | WorkerEvent::Error { generation, .. }
            | WorkerEvent::Idle { generation } => *generation,
            WorkerEvent::Status(s) => s.generation,
        }
    }
}

/// The callback that wakes the client (the viewer passes `ctx.request_repaint`).
pub type Wake = Arc<dyn Fn() + Send + Sync>;

enum Message {
    Job(Job),
    Quit,
}

/// The client's handle on the worker thread.
pub struct RenderWorker {
    jobs: SyncSender<Message>,
    events: Option<Receiver<WorkerEvent>>,
    generation: Arc<AtomicU64>,
    /// A job that did not fit in the channel; retried by [`RenderWorker::flush`].
    pending: Option<Job>,
    /// Signalled by the thread when it exits.
    exited: Receiver<()>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl RenderWorker {
    /// Starts the worker thread. `wake` is called (from worker threads) whenever events are
    /// ready.
    pub fn spawn(wake: Wake) -> Self {
        let (job_tx, job_rx) = sync_channel(JOB_CHANNEL);
        let (event_tx, event_rx) = sync_channel(EVENT_CHANNEL);
        let (exit_tx, exit_rx) = sync_channel(1);
        let generation = Arc::new(AtomicU64::new(0));
        let shared = generation.clone();
        let thread = std::thread::Builder::new()
            .name("glint-worker".into())
            .spawn(move || {
                let mut w = WorkerLoop {
                    jobs: job_rx,
                    events: event_tx,
                    generation: shared,
                    wake,
                    pool: None,
                    film: Film::new(0, 0),
                    cache: PrimaryCache::new(),
                };
                w.run();
                let _ = exit_tx.send(());
            })
            .ok();
        Self {
            jobs: job_tx,
            events: Some(event_rx),
            generation,
            pending: None,
            exited: exit_rx,
            thread,
        }
    }

    /// The generation of the newest job submitted.
    pub fn generation(&self) -> u64 {
        self.generation.load(Ordering::Acquire)
    }

    /// Abandons the current work and queues a job for `scene`; returns its generation. Never
    /// blocks: if the channel is full the job waits in [`RenderWorker::flush`].
    pub fn submit(&mut self, scene: Arc<Scene>, options: RenderOptions, scope: JobScope) -> u64 {
        let generation = self.generation.fetch_add(1, Ordering::AcqRel) + 1;
        self.pending = Some(Job {
            scene,
            options,
            generation,
            scope,
        });
        self.flush();
        generation
    }

    /// Sends a pending job if the channel has room. Call once per frame.
    pub fn flush(&mut self) {
        if let Some(job) = self.pending.take() {
            match self.jobs.try_send(Message::Job(job)) {
                Ok(()) => {}
                Err(TrySendError::Full(Message::Job(job))) => self.pending = Some(job),
                Err(_) => {}
            }
        }
    }

    /// The next event, if one is ready (sending a pending job first).
    pub fn try_recv(&mut self) -> Option<WorkerEvent> {
        self.flush();
        self.events.as_ref()?.try_recv().ok()
    }

    /// Waits up to `timeout` for the next event (for tests and headless clients), sending a
    /// pending job as soon as the channel has room.
    pub fn recv_timeout(&mut self, timeout: Duration) -> Option<WorkerEvent> {
        let deadline = Instant::now() + timeout;
        loop {
            self.flush();
            let step = if self.pending.is_some() {
                Duration::from_millis(2)
            } else {
                deadline.saturating_duration_since(Instant::now())
            };
            match self.events.as_ref()?.recv_timeout(step) {
                Ok(e) => return Some(e),
                Err(RecvTimeoutError::Disconnected) => return None,
                Err(RecvTimeoutError::Timeout) if Instant::now() >= deadline => return None,
                Err(RecvTimeoutError::Timeout) => {}
            }
        }
    }

    /// Whether the worker thread is still running.
    pub fn is_alive(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }

    /// Stops the worker: cancels the current generation, asks the thread to quit and waits at
    /// most `timeout` for it (render threads stop within a row of pixels). Returns whether it
    /// exited in time; a thread that did not is detached, never blocking the caller longer.
    pub fn shutdown(&mut self, timeout: Duration) -> bool {
        self.generation.fetch_add(1, Ordering::AcqRel);
        self.pending = None;
        // Dropping the receiver unblocks render threads waiting on a full event channel.
        self.events = None;
        let _ = self.jobs.try_send(Message::Quit);
        let Some(thread) = self.thread.take() else {
            return true;
        };
        // The job channel may be full of stale jobs; the worker drains them (they are stale)
        // and the Quit is retried until the deadline.
        let deadline = Instant::now() + timeout;
        loop {
            match self.exited.recv_timeout(Duration::from_millis(5)) {
                Ok(()) | Err(RecvTimeoutError::Disconnected) => {
                    let _ = thread.join();
                    return true;
                }
                Err(RecvTimeoutError::Timeout) => {
                    if Instant::now() >= deadline {
                        return false;
                    }
                    let _ = self.jobs.try_send(Message::Quit);
                }
            }
        }
    }
}

impl Drop for RenderWorker {
    fn drop(&mut self) {
        self.shutdown(Duration::from_millis(500));
    }
}

struct WorkerLoop {
    jobs: Receiver<Message>,
    events: SyncSender<WorkerEvent>,
    generation: Arc<AtomicU64>,
    wake: Wake,
    pool: Option<(usize, Arc<rayon::ThreadPool>)>,
    /// The film, kept between jobs so a new job does not pay for fresh memory.
    film: Film,
    /// Sample 0's primary hits and shadow results, for re-shading after shading-only edits.
    cache: PrimaryCache,
}

/// Why a job stopped.
enum Stop {
    Done,
    /// A render thread panicked (reported with [`WorkerEvent::Error`]).
    Failed,
    Stale,
    Disconnected,
}

impl WorkerLoop {
    fn run(&mut self) {
        let mut next: Option<Job> = None;
        loop {
            let job = match next.take() {
                Some(j) => j,
                // Idle (converged or nothing to do): block, using no CPU.
                None => match self.jobs.recv() {
                    Ok(Message::Job(j)) => j,
                    Ok(Message::Quit) | Err(_) => return,
                },
            };
            // Skip to the newest job queued.
            let mut job = job;
            loop {
                match self.jobs.try_recv() {
                    Ok(Message::Job(j)) => job = j,
                    Ok(Message::Quit) | Err(TryRecvError::Disconnected) => return,
                    Err(TryRecvError::Empty) => break,
                }
            }
            if job.generation != self.generation.load(Ordering::Acquire) {
                continue;
            }
            match self.render(&job) {
                Stop::Disconnected => return,
                Stop::Done | Stop::Failed | Stop::Stale => {}
            }
            // Look for a queued job without blocking; `None` means go idle.
            match self.jobs.try_recv() {
                Ok(Message::Job(j)) => next = Some(j),
                Ok(Message::Quit) | Err(TryRecvError::Disconnected) => return,
                Err(TryRecvError::Empty) => {}
            }
        }
    }

    fn send(&self, e: WorkerEvent) -> bool {
        let ok = self.events.send(e).is_ok();
        (self.wake)();
        ok
    }

    /// The rayon pool for `threads` threads, rebuilt only when the count changes.
    fn pool(&mut self, threads: usize) -> Arc<rayon::ThreadPool> {
        match &self.pool {
            Some((n, p)) if *n == threads => p.clone(),
            _ => {
                let p = Arc::new(thread_pool(threads));
                self.pool = Some((threads, p.clone()));
                p
            }
        }
    }

    fn render(&mut self, job: &Job) -> Stop {
        let mut film = std::mem::replace(&mut self.film, Film::new(0, 0));
        let mut cache = std::mem::take(&mut self.cache);
        let use_cache = job.options.reshade
            && job.scene.settings.view == crate::scene_desc::View::Shaded
            && super::reshade::cacheable(&job.scene);
        if use_cache {
            cache.prepare(&job.scene, job.options.skips);
        } else {
            cache.clear();
        }
        let mut stop = self.render_into(job, &mut film, use_cache.then_some(&cache));
        self.film = film;
        if matches!(stop, Stop::Done) && use_cache && job.scope == JobScope::Full && cache.resume_recording() {
            stop = self.record(job, &cache);
        }
        self.cache = cache;
        // Only for the current job: a client that already sent the next one must not see it.
        let current = self.generation.load(Ordering::Acquire) == job.generation;
        if matches!(stop, Stop::Done)
            && current
            && !self.send(WorkerEvent::Idle {
                generation: job.generation,
            })
        {
            return Stop::Disconnected;
        }
        stop
    }

    /// The record pass after a job whose render deferred recording the cache (its camera
    /// moved): sample 0 of every pixel traced into `cache` so that the next material or light
    /// edit re-shades from it; stopped, between rows, by a newer job.
    fn record(&mut self, job: &Job, cache: &PrimaryCache) -> Stop {
        let scene = &*job.scene;
        let generation = job.generation;
        let shared = self.generation.clone();
        let current = || shared.load(Ordering::Acquire) == generation;
        let tracer = Tracer {
            scene,
            skips: job.options.skips,
            sample: Default::default(),
        };
        let tiles = tiles_centre_first(
            scene.settings.width,
            scene.settings.height,
            job.options.tile_size.max(8),
        );
        let pool = self.pool(job.options.threads);
        // A panic stops the pass and loses only the rows being recorded (their next render
        // traces them); the image is already out.
        let recorded = pool
            .install(|| catch_unwind(AssertUnwindSafe(|| record_pass(&tracer, &tiles, &current, cache))))
            .unwrap_or(false);
        if recorded { Stop::Done } else { Stop::Stale }
    }

    fn render_into(&mut self, job: &Job, film: &mut Film, cache: Option<&PrimaryCache>) -> Stop {
        let scene = &*job.scene;
        let (w, h) = (scene.settings.width, scene.settings.height);
        let generation = job.generation;
        let shared = self.generation.clone();
        let current = || shared.load(Ordering::Acquire) == generation;
        let tile_size = aligned_tile_size(job.options.tile_size);
        let tiles = tiles_centre_first(w, h, tile_size);
        let coarse_tiles = tiles_centre_first(w, h, tile_size * COARSE_TILE_FACTOR);
        let passes: Vec<Pass> = match job.scope {
            JobScope::Full => schedule(scene.settings.spp, true),
            JobScope::PreviewOnly { finest_block } => schedule(1, true)
                .into_iter()
                .filter(|p| matches!(p, Pass::Coarse { block } if *block >= finest_block))
                .collect(),
        };
        if !self.send(WorkerEvent::Started {
            generation,
            width: w,
            height: h,
            tiles: tiles.len(),
            passes: passes.len(),
        }) {
            return Stop::Disconnected;
        }
        let tracer = Tracer {
            scene,
            skips: job.options.skips,
            sample: Default::default(),
        };
        let mut counters = RayCounters::default();
        let start = Instant::now();
        let events = self.events.clone();
        let wake = self.wake.clone();
        let pool = self.pool(job.options.threads);
        // Clear only what the first coarse pass reads before it starts; the rest after it.
        let first_stride = match passes.first() {
            Some(Pass::Coarse { block }) => *block,
            _ => 1,
        };
        let send = |e: WorkerEvent| {
            let ok = events.send(e).is_ok();
            wake();
            ok
        };
        // The whole job runs inside the pool (its parallel loops on the calling pool thread and
        // the others), so the worker thread hands over to the pool once per job instead of
        // twice per pass (each hand-over is a thread wake-up, which a loaded machine delays).
        // Set after the first preview when the cache kept nearly every value it asked for.
        let mut skip_finer_previews = false;
        pool.install(|| {
            film.reset_grid(w, h, first_stride);
            for (pass_index, &pass) in passes.iter().enumerate() {
                if !current() {
                    return Stop::Stale;
                }
                if skip_finer_previews && matches!(pass, Pass::Coarse { .. }) {
                    continue;
                }
                let pass_start = Instant::now();
                let disconnected = std::sync::atomic::AtomicBool::new(false);
                let tiles = match pass {
                    Pass::Coarse { .. } => &coarse_tiles,
                    Pass::Samples { .. } => &tiles,
                };
                let on_tile = |t: &FinishedTile| {
                    // A stale tile is never sent: this check and the client's generation
                    // filter together guarantee no tile of N is shown after N+1 started.
                    if !current() {
                        return false;
                    }
                    let event = WorkerEvent::Tile {
                        generation,
                        pass_index,
                        tile: t.tile,
                        stride: t.stride,
                        pixels: tile_display_values(t),
                    };
                    if events.send(event).is_err() {
                        disconnected.store(true, Ordering::Relaxed);
                        return false;
                    }
                    wake();
                    true
                };
                let report = run_pass(&tracer, film, tiles, pass, &current, cache, &on_tile);
                match report.end {
                    PassEnd::Done => {}
                    PassEnd::Panicked(payload) => {
                        let sent = send(WorkerEvent::Error {
                            generation,
                            message: format!("the render thread panicked: {}", panic_text(&*payload)),
                        });
                        return if sent { Stop::Failed } else { Stop::Disconnected };
                    }
                    PassEnd::Stopped if disconnected.load(Ordering::Relaxed) => return Stop::Disconnected,
                    PassEnd::Stopped => return Stop::Stale,
                }
                if !current() {
                    return Stop::Stale;
                }
                counters.add(&report.counters);
                let samples = report.samples;
                // Only a job that goes on to full resolution skips previews (a preview-only
                // job is all previews).
                if let (0, Pass::Coarse { .. }, JobScope::Full, Some(c)) = (pass_index, pass, job.scope, cache) {
                    skip_finer_previews = !finer_previews_pay(samples, c.reused().pixels);
                }
                let last_pass_s = pass_start.elapsed().as_secs_f64();
                let elapsed_s = start.elapsed().as_secs_f64();
                let spp_reached = match pass {
                    Pass::Coarse { .. } => 0,
                    Pass::Samples { target } => target,
                };
                let status = WorkerStatus {
                    generation,
                    pass,
                    pass_index,
                    pass_count: passes.len(),
                    spp_reached,
                    spp_target: scene.settings.spp,
                    elapsed_s,
                    last_pass_s,
                    mrays_per_s: counters.total_rays() as f64 / elapsed_s.max(1e-9) / 1e6,
                    counters,
                    pixels_stopped: (scene.settings.adaptive_threshold > 0.0 && spp_reached > 0).then(|| {
                        let stopped = film.pixels.par_iter().filter(|p| p.taken < spp_reached).count();
                        (stopped as u64, film.pixels.len() as u64)
                    }),
                    converged: pass_index + 1 == passes.len(),
                };
                if !send(WorkerEvent::Status(status)) {
                    return Stop::Disconnected;
                }
                // After the status, so the first preview is reported without waiting for it (it
                // writes the whole film: 44 MB at 1280x720); the next pass reads what it clears.
                if pass_index == 0 {
                    film.clear_off_grid(first_stride);
                }
            }
            Stop::Done
        })
    }
}

/// Linear display values of a finished tile, one per pixel of its pass's grid (the anchors of
/// a coarse pass, every pixel of a sample pass): what [`Film::display_value`] gives there once
/// the pass is done. Tiles are aligned to 8 pixels, so every coarse anchor of a pixel lies in
/// the pixel's own tile. After a coarse pass with block `b`, every pixel of a `b`-block shows
/// its anchor's value (its finer anchors are not sampled yet), so one value per anchor is the
/// whole tile.
fn tile_display_values(t: &FinishedTile) -> Vec<Vec3> {
    let g = TileGrid::new(t.tile, t.stride);
    let value = |x: u32, y: u32| anchor_fallback(x, y, |ax, ay| t.pixel(ax, ay).mean());
    let mut out = Vec::with_capacity(g.columns as usize * g.rows as usize);
    for j in 0..g.rows {
        let y = g.y0 + j * g.stride;
        out.extend((0..g.columns).map(|i| value(g.x0 + i * g.stride, y)));
    }
    out
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracer::film::PixelAccum;
    use crate::tracer::render::{TileResult, apply_tile};
    use crate::tracer::tiles::{anchor_of, expand_tile};

    /// The streamed display values, expanded from one per anchor, equal the film's own resolve
    /// pixel by pixel after every pass, including pixels whose sample was not finite (they fall
    /// back to a coarser anchor).
    #[test]
    fn tile_display_values_match_the_film() {
        let (w, h) = (40, 24);
        let mut film = Film::new(w, h);
        let tiles = tiles_centre_first(w, h, 16);
        let passes = [16, 8, 4, 2, 1];
        for (k, &stride) in passes.iter().enumerate() {
            let mut results = Vec::new();
            for &t in &tiles {
                let g = TileGrid::new(t, stride);
                let mut pixels = Vec::new();
                for j in 0..g.rows {
                    for i in 0..g.columns {
                        let (x, y) = (g.x0 + i * stride, g.y0 + j * stride);
                        let mut p: PixelAccum = *film.pixel(x, y);
                        if p.taken == 0 {
                            p.taken = 1;
                            // Every seventh pixel's sample is "not finite".
                            if !(x * 31 + y * 17 + k as u32).is_multiple_of(7) {
                                p.add(Vec3::new(x as f32, y as f32, k as f32));
                            }
                        }
                        pixels.push(p);
                    }
                }
                let r = TileResult {
                    tile: t,
                    pixels,
                    counters: RayCounters::default(),
                    samples: 0,
                    stride,
                };
                results.push((tile_display_values(&FinishedTile::from_result(&film, &r)), r));
            }
            for (_, r) in &results {
                apply_tile(&mut film, r);
            }
            for (values, r) in &results {
                let t = r.tile;
                assert_eq!(values.len(), r.pixels.len(), "one value per anchor");
                let shown = expand_tile(t, r.stride, values);
                let mut i = 0;
                for y in t.y0..t.y1 {
                    for x in t.x0..t.x1 {
                        // The film fills blocks of up to 8 pixels; the 1/16 preview shows its
                        // anchors (`schedule::COARSE_BLOCKS`).
                        let (ax, ay) = if stride == 16 { anchor_of(x, y, 16) } else { (x, y) };
                        assert_eq!(shown[i], film.display_value(ax, ay), "pass {stride} pixel ({x}, {y})");
                        i += 1;
                    }
                }
            }
        }
    }
}
