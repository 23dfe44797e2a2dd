//! The render side of the viewer: the build thread that turns descriptions into scenes, the
//! render worker that streams a scene's tiles, the generation whose tiles are shown, and the
//! image they are written into. It knows nothing of the document; the app hands it
//! descriptions to build and scenes to render.

use super::image_view::ImageView;
use super::tasks::BuildThread;
use crate::scene::Scene;
use crate::tracer::worker::{JobScope, RenderWorker, Wake, WorkerStatus};
use std::sync::Arc;
use std::time::Instant;

/// Frame-time budget for a preview while the camera is dragged.
const PREVIEW_BUDGET_S: f64 = 0.035;

/// Progress of the current generation, from the worker's events. Counted in pixels, not
/// tiles: coarse passes stream fewer, larger tiles than sample passes.
#[derive(Clone, Debug, Default)]
pub struct Progress {
    pub pass_index: usize,
    pub passes: usize,
    pub pixels_per_pass: u64,
    pub pixels_this_pass: u64,
}

impl Progress {
    pub fn fraction(&self) -> f32 {
        if self.passes == 0 || self.pixels_per_pass == 0 {
            return 0.0;
        }
        let pass = self.pixels_this_pass.min(self.pixels_per_pass) as f32 / self.pixels_per_pass as f32;
        ((self.pass_index as f32 + pass) / self.passes as f32).min(1.0)
    }
}

/// Builds, renders and shows: one generation at a time.
pub struct Renderer {
    /// The last scene that built; stays on screen when a later edit or file is broken.
    pub scene: Option<Arc<Scene>>,
    pub(super) builder: BuildThread,
    pub(super) build_id: u64,
    /// The newest build whose result was applied; older results are dropped. Results newer
    /// than this but older than `build_id` still apply (a drag shows intermediate cameras).
    pub(super) applied_build_id: u64,
    pub(super) worker: RenderWorker,
    /// The generation whose events are shown; older ones are ignored.
    pub generation: u64,
    pub(super) job_scope: JobScope,
    pub(super) render_started: Instant,
    /// A built scene waiting for the running preview to show its first pass.
    pub(super) deferred: bool,
    pub image: ImageView,
    pub status: Option<WorkerStatus>,
    pub progress: Progress,
    /// Render threads (0 = all cores); a viewer setting, not saved in the scene.
    pub threads: usize,
    /// Seconds the 1/16 and 1/8 preview passes last took together (every 8-anchor traced):
    /// the measured cost that picks the drag preview.
    pub(super) coarse8_s: Option<f64>,
    /// Seconds the 1/16 preview pass of the current generation took (part of `coarse8_s`).
    pub(super) coarse16_s: f64,
    /// Figures of the current generation for the statistics panel.
    pub render_stats: super::stats_panel::RenderStats,
}

impl Renderer {
    /// A renderer whose threads wake the UI through `wake`.
    pub(super) fn new(wake: Wake) -> Self {
        Self {
            scene: None,
            builder: BuildThread::spawn(wake.clone()),
            build_id: 0,
            applied_build_id: 0,
            worker: RenderWorker::spawn(wake),
            generation: 0,
            job_scope: JobScope::Full,
            render_started: Instant::now(),
            deferred: false,
            image: ImageView::new(),
            status: None,
            progress: Progress::default(),
            threads: 0,
            coarse8_s: None,
            coarse16_s: 0.0,
            render_stats: Default::default(),
        }
    }

    /// Whether a build or render is in flight.
    pub fn is_busy(&self) -> bool {
        self.builder.busy_since.is_some() || self.status.as_ref().is_none_or(|s| !s.converged)
    }

    /// The finest preview block whose cumulative cost fits the frame budget: a 1/b grid costs
    /// about 64/b^2 times the measured 1/8 grid (the 1/16 and 1/8 passes; adding 4 and 2 gives
    /// 4x and 16x).
    pub fn preview_block(&self) -> u32 {
        match self.coarse8_s {
            Some(c) if c * 16.0 <= PREVIEW_BUDGET_S => 2,
            Some(c) if c * 4.0 <= PREVIEW_BUDGET_S => 4,
            Some(_) => 8,
            None => 4,
        }
    }
}
