//! The viewer's state and frame loop: it owns the editable [`SceneDesc`] (the truth), sends
//! edits to the build thread, submits built snapshots to the render worker, and drains the
//! worker's tile events into the viewport texture. It never waits for the tracer.

use super::camera_ctl;
use super::document::{Document, Edit};
use super::renderer::{Progress, Renderer};

use super::tasks::{self, BuildRequest, FinalSettings, Task};
use crate::scene::assets::{DEFAULT_SCENE, DEFAULT_SCENE_NAME};
use crate::scene::{Scene, SceneSource};
use crate::scene_desc::{SceneDesc, parse_scene_str, save_scene_file};
use crate::tracer::render::RenderOptions;
use crate::tracer::worker::{JobScope, Wake, WorkerEvent};
use glam::Vec3;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Time the UI spends draining worker events per frame; the rest waits for the next frame.
const EVENT_BUDGET: Duration = Duration::from_millis(6);
/// Edits are autosaved to the recovery file this long after the last change.
const AUTOSAVE_DELAY: Duration = Duration::from_secs(2);
/// While dragging, a new camera waits at most this long for the running preview's first pass,
/// so that every drag shows frames instead of restarting before any tile arrives.
const PREVIEW_MIN_SHOW: Duration = Duration::from_millis(400);

/// What is selected in the inspector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Selection {
    None,
    Object(usize),
    Material(usize),
    Light(usize),
}

/// An action that would lose unsaved edits, waiting for the user's answer.
#[derive(Clone, Debug, PartialEq)]
pub enum Guarded {
    /// File > New: an empty scene (sky, light, ground), not yet saved anywhere.
    New,
    Open(PathBuf),
    Reload,
    Close,
}

pub use super::gizmo_ui::GizmoDrag;

/// Points the viewport may move, with the window unchanged, before its render follows (see
/// `GlintApp::fit_viewport`).
const PANEL_JITTER: f32 = 8.0;

/// Construction options (tests turn off the recovery file and the native dialog).
#[derive(Clone, Debug, Default)]
pub struct AppOptions {
    /// Folder for the autosave recovery file; `None` disables autosave and recovery.
    pub recovery_dir: Option<PathBuf>,
    /// The viewport's resolution rule at start (View > Pixel size).
    pub pixel_size: super::viewport::PixelSize,
    /// Print what the end-to-end script checks from outside on standard error
    /// (`GLINT_LOG_UI`): each new viewport render size, where the gizmo's arrows are drawn,
    /// and what a gizmo drag moved.
    pub log_ui: bool,
    /// Native file dialogs or Glint's picker (`GLINT_FILE_DIALOG`).
    pub file_dialogs: super::dialogs::FileDialogs,
}

pub struct GlintApp {
    /// The document: the description being edited, its file, history and selection.
    pub doc: Document,
    /// The render side: build thread, worker, the current generation and its image.
    pub render: Renderer,
    /// The last build, open or render error, shown until the next success.
    pub error: Option<String>,
    /// Informational messages (warnings, export results), newest last.
    pub messages: Vec<String>,
    pub(super) camera_dragging: bool,
    /// Where File > Export Image last wrote (the name the chooser proposes).
    pub(super) export_path: PathBuf,
    /// Where the Render Final dialog writes.
    pub final_path: PathBuf,
    pub(super) final_settings: FinalSettings,
    pub(super) tasks: Vec<Task>,
    /// The file choosers and the Render Final dialog.
    pub dialogs: super::dialogs::DialogState,
    pub(super) confirm: Option<Guarded>,
    close_allowed: bool,
    title: String,
    pub(super) wake: Wake,
    /// The viewport rectangle the image was drawn in last frame (screen points).
    pub(super) viewport_rect: Option<egui::Rect>,
    /// How the viewport's render resolution follows its size (View > Pixel size).
    pub pixel_size: super::viewport::PixelSize,
    /// The render size and field of view the viewport asks for (None: the scene's own).
    pub viewport_fit: Option<super::viewport::ViewportFit>,
    /// Whether the final render's frame is drawn over the viewport (View > Camera frame).
    pub show_camera_frame: bool,
    pub(super) log_ui: bool,
    /// The gizmo arrows last logged (with `log_ui`), so each placement is logged once.
    pub(super) logged_gizmo: Option<Vec<(i32, i32, i32, i32)>>,
    /// The screen's scale, the window's content area and the viewport's available area the
    /// render was last fitted to.
    pixels_per_point: f32,
    window_rect: egui::Rect,
    viewport_avail: Option<egui::Rect>,
    /// Snapshot A, the loaded reference and the comparison shown (display only).
    pub compare: super::compare::CompareState,
    /// The ray-tree inspector: mode, inspected pixel and its tree (display only).
    pub ray_tree: super::ray_tree::RayTreeState,
    /// Every message and error with its time: the *Log* panel and the toasts.
    pub log: super::log_panel::LogState,
    /// The selected object's outline (object ids under the pixels, cast off the UI thread).
    pub outline: super::outline::OutlineState,
    /// Which panels show (View > Panels).
    pub show_file_bar: bool,
    pub show_inspector: bool,
    pub show_tools: bool,
    /// The translate gizmo's drag in progress: the axis, where it began (film pixels), the
    /// gizmo's centre then (the built scene's frame) and the moved value as it was.
    pub gizmo_drag: Option<GizmoDrag>,
    /// A group move's starts (see [`super::gizmo_ui::GroupMove`]).
    pub(super) gizmo_group: super::gizmo_ui::GroupMove,
    /// Translate, rotate or scale (W, E, R).
    pub gizmo_mode: super::gizmo::Mode,
    /// Whether the gizmo follows the object's own axes (View > Local axes).
    pub gizmo_local: bool,
    /// What the menus, toolbar and keys asked for this frame (see [`super::commands`]).
    pub(super) commands: Vec<super::commands::Command>,
}

pub use super::dialogs::DialogPurpose;

impl GlintApp {
    /// A viewer on `scene`, or on `scenes/default.toml` if it exists in the working folder,
    /// else on the embedded default scene.
    pub fn new(ctx: &egui::Context, scene: Option<PathBuf>, options: AppOptions) -> Self {
        let repaint = ctx.clone();
        let wake: Wake = Arc::new(move || repaint.request_repaint());
        let default_path = Path::new(DEFAULT_SCENE_NAME);
        let desc = parse_scene_str(DEFAULT_SCENE, default_path).unwrap_or_else(|e| {
            // The embedded scene is tested; this branch is unreachable in a release.
            panic!("embedded default scene: {e}")
        });
        let source = SceneSource::for_file(default_path, Some(DEFAULT_SCENE.to_string()));
        let recent = options
            .recovery_dir
            .as_deref()
            .map(tasks::read_recent)
            .unwrap_or_default();
        let final_settings = FinalSettings {
            width: desc.render.width,
            height: desc.render.height,
            spp: desc.render.spp,
            threads: 0,
        };
        let mut app = Self {
            doc: Document::new(desc, source, options.recovery_dir, recent),
            render: Renderer::new(wake.clone()),
            error: None,
            messages: Vec::new(),
            camera_dragging: false,
            export_path: "glint.png".into(),
            final_path: "final.png".into(),
            final_settings,
            tasks: Vec::new(),
            dialogs: super::dialogs::DialogState::new(options.file_dialogs),
            confirm: None,
            close_allowed: false,
            title: String::new(),
            wake,
            viewport_rect: None,
            pixel_size: options.pixel_size,
            viewport_fit: None,
            show_camera_frame: true,
            log_ui: options.log_ui,
            logged_gizmo: None,
            pixels_per_point: 1.0,
            window_rect: egui::Rect::NOTHING,
            viewport_avail: None,
            compare: Default::default(),
            ray_tree: super::ray_tree::RayTreeState::new(),
            log: Default::default(),
            outline: Default::default(),
            gizmo_drag: None,
            gizmo_group: Default::default(),
            gizmo_mode: Default::default(),
            gizmo_local: false,
            commands: Vec::new(),
            show_file_bar: true,
            show_inspector: true,
            show_tools: true,
        };
        let initial = scene.or_else(|| default_path.is_file().then(|| default_path.to_path_buf()));
        match initial {
            Some(path) => app.open_now(path),
            None => app.request_build(),
        }
        app
    }

    /// The window title: scene name, with `*` for unsaved edits.
    pub fn title(&self) -> String {
        let name = self
            .doc
            .scene_path
            .as_deref()
            .and_then(Path::file_name)
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "default scene (embedded)".into());
        format!("{}{} — Glint", if self.doc.is_dirty() { "* " } else { "" }, name)
    }

    /// Sends the current description to the build thread, at the viewport's size.
    /// Rebuilds everything (a file opened, an undo, the viewport's size changed).
    pub(super) fn request_build(&mut self) {
        self.request_build_for(&[Edit::Structure]);
    }

    /// Sends the description to the build thread with the edits that made it.
    pub(super) fn request_build_for(&mut self, edits: &[Edit]) {
        self.render.build_id += 1;
        let fit = self.current_fit();
        if fit != self.viewport_fit && self.log_ui {
            match fit {
                Some(f) => eprintln!("glint: viewport render {}x{}", f.width, f.height),
                None => eprintln!(
                    "glint: viewport render {}x{} (scene resolution)",
                    self.doc.desc().render.width,
                    self.doc.desc().render.height
                ),
            }
        }
        self.viewport_fit = fit;
        self.render.builder.send(BuildRequest::Edit {
            id: self.render.build_id,
            desc: super::viewport::apply(self.doc.desc(), fit.as_ref()),
            source: self.doc.source.clone(),
            edits: edits.to_vec(),
            revisions: Arc::new(self.doc.revisions().clone()),
        });
    }

    /// The fit of the current description to the viewport as of the last frame (None at the
    /// scene's resolution, or before the first frame).
    fn current_fit(&self) -> Option<super::viewport::ViewportFit> {
        super::viewport::fit_desc(self.doc.desc(), self.pixel_rule()?)
    }

    /// Opens `path` (off the UI thread); the current scene stays until it has built.
    pub(super) fn open_now(&mut self, path: PathBuf) {
        self.render.build_id += 1;
        self.render.builder.send(BuildRequest::Open {
            id: self.render.build_id,
            path,
            pixel_rule: self.pixel_rule(),
        });
    }

    /// Where the image was drawn last frame (points).
    pub fn image_rect(&self) -> Option<egui::Rect> {
        self.viewport_rect
    }

    /// The viewport's available area (points) as of the last frame.
    pub fn viewport_avail(&self) -> Option<egui::Rect> {
        self.viewport_avail
    }

    /// The pixel size in force: the scene's resolution while an image comparison holds a
    /// snapshot or a reference (they have their own size), else the chosen one.
    pub fn effective_pixel_size(&self) -> super::viewport::PixelSize {
        let c = &self.compare;
        if c.mode != super::compare::CompareMode::Off || c.snapshot.is_some() || c.reference.is_some() {
            super::viewport::PixelSize::Scene
        } else {
            self.pixel_size
        }
    }

    /// What a build of a newly opened file needs to fit the viewport: its physical size and
    /// divider (the field of view comes from the file).
    fn pixel_rule(&self) -> Option<super::viewport::PixelRule> {
        let rect = self.viewport_avail?;
        let ppp = self.pixels_per_point;
        let divider = self.effective_pixel_size().divider(ppp)?;
        Some(((rect.width() * ppp, rect.height() * ppp), divider))
    }

    /// Fits the render to the viewport (`avail` points in a window whose content is `window`,
    /// at `pixels_per_point`): a new size (a resize, another pixel size or screen) rebuilds
    /// the scene (the geometry comes from the cache) and re-renders.
    ///
    /// Side panels shrink-wrap text that changes every frame (the statistics), which moves
    /// the viewport's edge by a pixel back and forth; following that would restart the render
    /// forever. So with the window unchanged the viewport must move by more than
    /// [`PANEL_JITTER`] points (a panel dragged by hand) before the render follows.
    pub(super) fn fit_viewport(&mut self, window: egui::Rect, avail: egui::Rect, pixels_per_point: f32) {
        let moved = |a: egui::Rect, b: egui::Rect| (a.size() - b.size()).abs().max_elem() > PANEL_JITTER;
        let refit = window != self.window_rect
            || pixels_per_point != self.pixels_per_point
            || self.viewport_avail.is_none_or(|old| moved(old, avail));
        if refit {
            self.window_rect = window;
            self.pixels_per_point = pixels_per_point;
            self.viewport_avail = Some(avail);
        }
        if self.current_fit() != self.viewport_fit && self.render.scene.is_some() {
            self.request_build();
        }
    }

    /// Runs `action`, first asking when it would drop unsaved edits.
    pub fn guarded(&mut self, action: Guarded) {
        if self.doc.is_dirty() {
            self.confirm = Some(action);
        } else {
            self.perform(action);
        }
    }

    pub(super) fn perform(&mut self, action: Guarded) {
        match action {
            Guarded::New => self.new_scene(),
            Guarded::Open(path) => self.open_now(path),
            Guarded::Reload => match self.doc.scene_path.clone() {
                Some(p) => self.open_now(p),
                None => self
                    .messages
                    .push("the embedded default scene has no file to reload".into()),
            },
            Guarded::Close => {
                self.close_allowed = true;
                self.forget_recovery();
            }
        }
    }

    /// Replaces the document with an empty scene that has no file yet (Save asks where).
    fn new_scene(&mut self) {
        let desc = crate::scene::model_scene::empty_scene();
        let dir = self
            .doc
            .scene_path
            .as_deref()
            .and_then(Path::parent)
            .map(Path::to_path_buf)
            .or_else(|| std::env::current_dir().ok())
            .unwrap_or_default();
        self.doc.source = SceneSource::for_file(&dir.join("untitled.toml"), None);
        self.doc.replace(desc.clone());
        self.doc.saved_desc = desc;
        self.doc.home_camera = self.doc.desc().camera.clone();
        self.doc.scene_path = None;
        self.doc.history.clear();
        self.doc.edit_before = None;
        self.doc.select_objects(&[]);
        self.messages.push("new scene".into());
        self.request_build();
    }

    /// Abandons the current render and starts one of the current scene.
    pub(super) fn start_render(&mut self) {
        let Some(scene) = self.render.scene.clone() else { return };
        self.render.job_scope = if self.camera_dragging {
            JobScope::PreviewOnly {
                finest_block: self.render.preview_block(),
            }
        } else {
            JobScope::Full
        };
        let options = RenderOptions {
            threads: self.render.threads,
            ..Default::default()
        };
        self.render.deferred = false;
        self.render.render_started = Instant::now();
        self.render.generation = self.render.worker.submit(scene, options, self.render.job_scope);
        self.render.status = None;
        self.render.progress = Progress::default();
    }

    fn poll_builds(&mut self, ctx: &egui::Context) {
        while let Some(built) = self.render.builder.try_recv() {
            let latest = built.id == self.render.build_id;
            if latest {
                self.render.builder.busy_since = None;
            }
            if built.id <= self.render.applied_build_id {
                continue;
            }
            match built.result {
                Ok((desc, source, scene)) => {
                    if let Some(path) = built.opened {
                        // Edits queued before this file arrived belong to the old scene.
                        self.render.applied_build_id = self.render.build_id;
                        self.doc.replace(desc.clone());
                        self.doc.saved_desc = desc;
                        self.doc.home_camera = self.doc.desc().camera.clone();
                        self.doc.source = source;
                        self.doc.scene_path = Some(path.clone());
                        self.doc.history.clear();
                        self.doc.edit_before = None;
                        self.doc.selection = Selection::None;
                        self.final_settings.width = self.doc.desc().render.width;
                        self.final_settings.height = self.doc.desc().render.height;
                        self.final_settings.spp = self.doc.desc().render.spp;
                        self.render.image.set_exposure(self.doc.desc().render.exposure_ev);
                        self.viewport_fit = built.fit;
                        self.messages
                            .push(format!("opened {} in {:.2} s", path.display(), built.seconds));
                        self.remember(&path);
                    } else {
                        self.render.applied_build_id = built.id;
                    }
                    self.messages
                        .extend(scene.warnings.iter().map(|w| format!("warning: {w}")));
                    self.render.scene = Some(Arc::new(scene));
                    self.error = None;
                    let preview_showing =
                        self.render.status.is_some() || self.render.render_started.elapsed() >= PREVIEW_MIN_SHOW;
                    if self.camera_dragging && !preview_showing {
                        self.render.deferred = true;
                    } else {
                        self.start_render();
                    }
                }
                Err(e) => {
                    if let Some(path) = &built.opened {
                        self.error = Some(format!(
                            "could not open {}: {e}\n(the previous scene is kept)",
                            path.display()
                        ));
                        if self.render.scene.is_none() {
                            // Nothing good yet (a bad file on the command line): show the default.
                            self.request_build();
                        }
                    } else if latest {
                        self.error = Some(format!("{e}\n(the last good scene stays on screen)"));
                    }
                }
            }
            ctx.request_repaint();
        }
    }

    fn poll_worker(&mut self, ctx: &egui::Context) {
        self.render.worker.flush();
        let start = Instant::now();
        while start.elapsed() < EVENT_BUDGET {
            let Some(e) = self.render.worker.try_recv() else { return };
            if e.generation() != self.render.generation {
                continue;
            }
            match e {
                WorkerEvent::Started {
                    width, height, passes, ..
                } => {
                    self.render.image.ensure_size(ctx, width, height);
                    self.render.progress = Progress {
                        pass_index: 0,
                        passes,
                        pixels_per_pass: width as u64 * height as u64,
                        pixels_this_pass: 0,
                    };
                }
                WorkerEvent::Tile {
                    tile,
                    stride,
                    pixels,
                    pass_index,
                    ..
                } => {
                    if pass_index != self.render.progress.pass_index {
                        self.render.progress.pass_index = pass_index;
                        self.render.progress.pixels_this_pass = 0;
                    }
                    self.render.progress.pixels_this_pass += tile.width() as u64 * tile.height() as u64;
                    self.render.image.write_tile(tile, stride, &pixels);
                }
                WorkerEvent::Status(s) => {
                    // The 1/16 and 1/8 passes together trace every 8-anchor once.
                    match s.pass {
                        crate::tracer::Pass::Coarse { block: 16 } => self.render.coarse16_s = s.last_pass_s,
                        crate::tracer::Pass::Coarse { block: 8 } => {
                            self.render.coarse8_s = Some(self.render.coarse16_s + s.last_pass_s);
                        }
                        _ => {}
                    }
                    self.render.progress.pass_index = s.pass_index + 1;
                    self.render.progress.pixels_this_pass = 0;
                    self.render.render_stats.observe(&s);
                    self.render.status = Some(s);
                }
                WorkerEvent::Error { message, .. } => {
                    self.error = Some(format!("{message}\n(edit the scene to try again)"));
                }
                // The status that said `converged` already told the person all there is.
                WorkerEvent::Idle { .. } => {}
            }
        }
        // Budget spent with events left: come back next frame.
        ctx.request_repaint();
    }

    fn poll_tasks(&mut self) {
        let mut i = 0;
        while i < self.tasks.len() {
            match self.tasks[i].take_result() {
                Some(Ok(msg)) => {
                    self.messages.push(msg);
                    self.tasks.remove(i);
                }
                Some(Err(e)) => {
                    self.error = Some(e);
                    self.tasks.remove(i);
                }
                None => i += 1,
            }
        }
        self.poll_dialog();
    }

    /// Sets material `i`'s albedo texture to an image file (stored as an absolute path, like
    /// added meshes, so the scene still finds it when saved elsewhere).
    pub(super) fn set_albedo_texture(&mut self, i: usize, path: &Path) {
        let texture = absolute(path).display().to_string();
        self.doc.edit(Edit::Material(i), |d| {
            if let Some(m) = d.materials.get_mut(i) {
                m.albedo_texture = Some(texture);
            }
        });
    }

    /// A `.toml` opens as the scene, and so does a model (`.obj`, `.gltf`, `.glb`: a scene
    /// made for it, framed and lit; File > Import Model adds one to the scene instead); an
    /// image becomes the selected material's texture.
    pub(super) fn open_dropped_or_picked(&mut self, path: PathBuf) {
        if super::material_texture::is_texture_file(&path) {
            match self.doc.selection {
                Selection::Material(i) => self.set_albedo_texture(i, &path),
                _ => self
                    .messages
                    .push("select a material first to drop a texture on it".into()),
            }
            return;
        }
        self.guarded(Guarded::Open(path));
    }

    fn handle_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped: Vec<PathBuf> = ctx.input(|i| i.raw.dropped_files.iter().map(|f| f.path().to_path_buf()).collect());
        for p in dropped {
            self.open_dropped_or_picked(p);
        }
    }

    /// Commits an edit in progress to the history.
    fn commit_edit(&mut self) {
        if let Some(before) = self.doc.edit_before.take() {
            self.doc.history.push(before);
        }
    }

    pub fn undo(&mut self) {
        self.commit_edit();
        if self.doc.undo() {
            self.after_replace();
        }
    }

    pub fn redo(&mut self) {
        self.commit_edit();
        if self.doc.redo() {
            self.after_replace();
        }
    }

    fn after_replace(&mut self) {
        self.render.image.set_exposure(self.doc.desc().render.exposure_ev);
        self.doc.clamp_selection();
        self.request_build();
        self.doc.last_edit = Some(Instant::now());
    }

    /// Reacts to this frame's edits, as the document recorded them: the exposure alone
    /// re-resolves the image; every other edit goes to the build thread (which rebuilds what
    /// it names) and starts a new generation.
    fn after_edits(&mut self, ctx: &egui::Context) {
        let edits = self.doc.take_edits();
        if std::mem::take(&mut self.doc.replaced) {
            return;
        }
        if !edits.is_empty() {
            self.render.image.set_exposure(self.doc.desc().render.exposure_ev);
            let rebuild: Vec<Edit> = edits.into_iter().filter(|e| *e != Edit::Exposure).collect();
            if !rebuild.is_empty() {
                self.request_build_for(&rebuild);
            }
        }
        if self.doc.edit_before.is_some() && !ctx.input(|i| i.pointer.any_down()) {
            self.commit_edit();
        }
    }

    /// Edit > Duplicate: copies of the selected objects, selected in their place.
    pub fn duplicate_selected(&mut self) {
        let mut copies = Vec::new();
        for i in self.doc.selected_objects() {
            self.doc.edit(Edit::Structure, |d| {
                let mut o = d.objects[i].clone();
                o.name = o.name.map(|n| format!("{n} copy"));
                d.objects.push(o);
                copies.push(d.objects.len() - 1);
            });
        }
        if !copies.is_empty() {
            self.doc.select_objects(&copies);
        }
    }

    /// Edit > Delete: removes the selected objects or light (one undo step).
    pub fn delete_selected(&mut self) {
        let mut objects = self.doc.selected_objects();
        match self.doc.selection {
            Selection::Object(_) => {
                objects.sort_unstable();
                self.doc.edit(Edit::Structure, |d| {
                    for &i in objects.iter().rev() {
                        d.objects.remove(i);
                    }
                });
            }
            Selection::Light(i) if i < self.doc.desc().lights.len() => {
                self.doc.edit(Edit::Structure, |d| d.lights.remove(i));
            }
            _ => return,
        }
        self.doc.select_objects(&[]);
    }

    /// Edit > Hide / Show: a hidden object is not rendered, hit or lit by. With several
    /// selected, all are hidden unless all already are (then all are shown).
    pub fn toggle_selected_visible(&mut self) {
        let objects = self.doc.selected_objects();
        let all_hidden = objects
            .iter()
            .all(|&i| self.doc.desc().objects[i].visible == Some(false));
        for i in objects {
            self.doc.edit(Edit::Object(i), |d| {
                d.objects[i].visible = if all_hidden { None } else { Some(false) };
            });
        }
    }

    /// Points the camera at the whole scene.
    pub fn frame_scene(&mut self) {
        if let Some(b) = self.render.scene.as_ref().map(|s| s.geometry.bounds) {
            self.frame_box(b.min, b.max);
        }
    }

    /// Points the camera at a box of the built scene (relative to its local origin).
    fn frame_box(&mut self, min: Vec3, max: Vec3) {
        if let Some(o) = self.render.scene.as_ref().map(|s| s.origin) {
            self.doc.edit(Edit::Camera, |d| {
                camera_ctl::frame(&mut d.camera, o + min.as_dvec3(), o + max.as_dvec3())
            });
        }
    }

    /// Puts `path` first in File > Open Recent (kept only where a recovery folder is).
    fn remember(&mut self, path: &Path) {
        if let Some(dir) = self.doc.recovery_dir.clone()
            && let Err(e) = tasks::remember_recent(&dir, &mut self.doc.recent, path)
        {
            self.messages
                .push(format!("warning: cannot keep the recent files list: {e}"));
        }
    }

    /// Points the camera at the selected object (View > Frame Selected).
    pub fn frame_selected(&mut self) {
        if let Some((min, max)) = self.selection_bounds() {
            self.frame_box(min, max);
        }
    }

    /// The box around every selected object (the built scene's frame).
    pub fn selection_bounds(&self) -> Option<(Vec3, Vec3)> {
        self.doc
            .selected_objects()
            .into_iter()
            .filter_map(|i| self.object_bounds(i))
            .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)))
    }

    pub fn reset_camera(&mut self) {
        let home = self.doc.home_camera.clone();
        self.doc.edit(Edit::Camera, |d| d.camera = home);
    }

    /// Selects the object under film position (`fx`, `fy`) pixels, by a ray cast through the
    /// tracer's geometry.
    pub fn pick(&mut self, fx: f32, fy: f32) {
        let Some(scene) = &self.render.scene else { return };
        let hit = super::outline::object_at(scene, fx, fy).map(|o| o as usize);
        self.doc.select_objects(hit.as_slice());
    }

    /// Shift + click in the viewport: the object under film position (fx, fy) joins the
    /// selection or leaves it.
    pub fn pick_toggle(&mut self, fx: f32, fy: f32) {
        let Some(scene) = &self.render.scene else { return };
        if let Some(o) = super::outline::object_at(scene, fx, fy) {
            self.doc.toggle_selected(o as usize);
        }
    }

    /// Thin-lens focus on the surface under film position (fx, fy): the focal plane moves to
    /// that hit's distance along the optical axis. Misses change nothing.
    pub fn focus_at(&mut self, fx: f32, fy: f32) {
        let Some(scene) = &self.render.scene else { return };
        let cam = scene.camera;
        let ray = crate::math::Ray::new(cam.position, cam.direction_through(fx, fy));
        let mut cost = crate::scene::geometry::TraversalCost::default();
        if let Some(hit) = scene.intersect(&ray, f32::INFINITY, &mut cost) {
            let along_axis = hit.t * ray.d.dot(cam.forward);
            if along_axis.is_finite() && along_axis > 0.0 {
                self.doc
                    .edit(Edit::Camera, |d| d.camera.focus_distance = Some(along_axis));
            }
        }
    }

    /// World-space bounds of object `index` in the current scene.
    pub fn object_bounds(&self, index: usize) -> Option<(Vec3, Vec3)> {
        let g = &self.render.scene.as_ref()?.geometry;
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for s in g.spheres.iter().filter(|s| s.object as usize == index) {
            min = min.min(s.center - s.radius);
            max = max.max(s.center + s.radius);
        }
        // A mesh's box is its instance's: the transformed object-space box (exact for an
        // untransformed mesh, a little loose for a rotated one), with no pass over triangles.
        for inst in g.instances.iter().filter(|i| i.object as usize == index) {
            min = min.min(inst.bounds.min);
            max = max.max(inst.bounds.max);
        }
        min.cmple(max).all().then_some((min, max))
    }

    pub fn save(&mut self) {
        match self.doc.scene_path.clone() {
            // A model opens as a scene made for it; saving must not write TOML over it: ask
            // where the scene file goes, as for a scene that has no file yet.
            Some(p) if crate::scene::model_scene::is_model_path(&p) => {
                self.messages.push(format!(
                    "{} is a model file: choose where to save the scene",
                    p.display()
                ));
                self.ask_path(DialogPurpose::SaveAs);
            }
            Some(p) => self.save_as(p),
            None => self.ask_path(DialogPurpose::SaveAs),
        }
    }

    pub fn save_as(&mut self, path: PathBuf) {
        // Relative mesh paths are relative to the scene file: saving elsewhere would break
        // them, so rewrite them against the new folder.
        let mut desc = self.doc.desc().clone();
        let new_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        if new_dir != self.doc.source.base_dir {
            for o in &mut desc.objects {
                if let Some(p) = &o.path {
                    let old = self.doc.source.base_dir.join(p);
                    if Path::new(p).is_relative()
                        && (old.exists() || crate::scene::assets::embedded_asset(&old).is_none())
                    {
                        o.path = Some(absolute(&old).display().to_string());
                    }
                }
            }
        }
        match save_scene_file(&desc, &path) {
            Ok(()) => {
                // Paths made absolute for the new folder: the same files, nothing to rebuild.
                self.doc.saved_as(desc);
                self.doc.saved_desc = self.doc.desc().clone();
                self.doc.source = SceneSource::for_file(&path, std::fs::read_to_string(&path).ok());
                self.doc.scene_path = Some(path.clone());
                self.messages.push(format!("saved {}", path.display()));
                self.remember(&path);
                self.forget_recovery();
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    /// Exports the image as accumulated now (PNG sRGB 8-bit or EXR linear, by extension).
    pub fn export_current(&mut self, path: PathBuf) {
        if self.render.image.linear.is_empty() {
            self.error = Some("nothing rendered yet to export".into());
            return;
        }
        let task = tasks::export_current(
            path,
            self.render.image.linear.clone(),
            self.render.image.width,
            self.render.image.height,
            self.render.image.exposure_ev(),
            self.wake.clone(),
        );
        self.tasks.push(task);
    }

    /// Renders the scene at the final settings in the background, then saves it.
    pub fn render_final(&mut self, path: PathBuf) {
        let mut settings = self.final_settings;
        settings.threads = self.render.threads;
        let task = tasks::render_final(self.doc.desc(), &self.doc.source, settings, path, self.wake.clone());
        self.tasks.push(task);
    }

    /// Whether background tasks (exports, final renders) are running.
    pub fn tasks_running(&self) -> usize {
        self.tasks.len()
    }

    /// Renders `scene` directly, bypassing the builder (diagnostics and tests of the error
    /// path, e.g. a scene made inconsistent on purpose).
    pub fn render_snapshot(&mut self, scene: Scene) {
        self.render.scene = Some(Arc::new(scene));
        self.start_render();
    }

    fn autosave(&mut self) {
        let Some(dir) = &self.doc.recovery_dir else { return };
        let quiet = self.doc.last_edit.is_some_and(|t| t.elapsed() >= AUTOSAVE_DELAY);
        if self.doc.is_dirty() && quiet && self.doc.autosaved.as_ref() != Some(self.doc.desc()) {
            match tasks::write_recovery(dir, self.doc.desc(), &self.doc.source) {
                Ok(()) => self.doc.autosaved = Some(self.doc.desc().clone()),
                Err(e) => {
                    self.messages.push(format!("autosave failed: {e}"));
                    self.doc.autosaved = Some(self.doc.desc().clone());
                }
            }
        }
    }

    pub(super) fn forget_recovery(&mut self) {
        if let Some(dir) = &self.doc.recovery_dir {
            tasks::remove_recovery(dir);
        }
        self.doc.autosaved = None;
    }

    /// Replaces the description with a recovered one (unsaved, so marked dirty).
    pub(super) fn recover(&mut self, desc: SceneDesc, original: PathBuf) {
        self.commit_edit();
        self.doc.history.push(self.doc.desc().clone());
        if original.is_file() && self.doc.scene_path.as_deref() != Some(original.as_path()) {
            self.doc.source = SceneSource::for_file(&original, None);
            self.doc.scene_path = Some(original);
        }
        self.doc.replace(desc);
        self.after_replace();
    }

    /// One frame: drain results, draw the panels, react to edits. This is `eframe::App::ui`
    /// without the frame, so tests drive it directly.
    pub fn frame_ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        // Everything below may edit the description (drops, dialogs, keys, widgets), each
        // edit through `Document::edit`; an opened file or an undo replaces it instead
        // (`Document::replace`), which is not an edit.
        self.poll_builds(&ctx);
        self.poll_worker(&ctx);
        if self.render.deferred
            && (self.render.status.is_some() || self.render.render_started.elapsed() >= PREVIEW_MIN_SHOW)
        {
            self.start_render();
        }
        if self.render.deferred {
            ctx.request_repaint_after(PREVIEW_MIN_SHOW);
        }
        self.poll_tasks();
        self.handle_dropped_files(&ctx);
        self.shortcuts(&ctx);
        self.log.follow(&self.messages, self.error.as_ref(), Instant::now());
        self.panels_ui(ui);
        self.apply_commands();
        self.dialogs_ui(&ctx);
        self.after_edits(&ctx);
        self.autosave();
        self.window_ui(&ctx);
        if !self.tasks.is_empty() || self.render.builder.busy_since.is_some() || self.dialogs.is_busy() {
            ctx.request_repaint_after(Duration::from_millis(100));
        }
    }

    /// Title, close requests and the dialogs that ask before losing edits.
    fn window_ui(&mut self, ctx: &egui::Context) {
        let title = self.title();
        if title != self.title {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title = title;
        }
        if ctx.input(|i| i.viewport().close_requested()) && !self.close_allowed {
            if self.doc.is_dirty() {
                ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
                self.confirm = Some(Guarded::Close);
            } else {
                self.forget_recovery();
            }
        }
        self.confirm_ui(ctx);
        self.shortcut_sheet(ctx);
    }

    fn confirm_ui(&mut self, ctx: &egui::Context) {
        if let Some(action) = self.confirm.clone() {
            let what = match &action {
                Guarded::New => "start a new scene".into(),
                Guarded::Open(p) => format!("open {}", p.display()),
                Guarded::Reload => "reload from disk".into(),
                Guarded::Close => "quit".into(),
            };
            let mut answer = None;
            egui::Modal::new(egui::Id::unique("glint-confirm")).show(ctx, |ui| {
                ui.heading("Unsaved changes");
                ui.label(format!("The scene has unsaved edits. Save them before you {what}?"));
                ui.horizontal(|ui| {
                    if ui.button("Save").clicked() {
                        answer = Some(1);
                    }
                    if ui.button("Discard edits").clicked() {
                        answer = Some(2);
                    }
                    if ui.button("Cancel").clicked() {
                        answer = Some(0);
                    }
                });
            });
            match answer {
                Some(1) => {
                    self.confirm = None;
                    self.save();
                    if !self.doc.is_dirty() {
                        self.run_confirmed(ctx, action);
                    }
                }
                Some(2) => {
                    self.confirm = None;
                    self.run_confirmed(ctx, action);
                }
                Some(_) => self.confirm = None,
                None => {}
            }
        } else if self.render.scene.is_some()
            && let Some((desc, original)) = self.doc.recovery_offer.clone()
        {
            let mut answer = None;
            egui::Modal::new(egui::Id::unique("glint-recover")).show(ctx, |ui| {
                ui.heading("Recover unsaved edits?");
                ui.label(format!(
                    "Glint did not exit cleanly last time. Edits of {} were autosaved.",
                    original.display()
                ));
                ui.horizontal(|ui| {
                    if ui.button("Recover").clicked() {
                        answer = Some(true);
                    }
                    if ui.button("Discard recovery").clicked() {
                        answer = Some(false);
                    }
                });
            });
            match answer {
                Some(true) => {
                    self.doc.recovery_offer = None;
                    self.recover(desc, original);
                }
                Some(false) => {
                    self.doc.recovery_offer = None;
                    self.forget_recovery();
                }
                None => {}
            }
        }
    }

    fn run_confirmed(&mut self, ctx: &egui::Context, action: Guarded) {
        let close = action == Guarded::Close;
        self.perform(action);
        if close {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    /// Stops the worker (bounded wait) and removes the recovery file on a clean exit.
    pub fn shutdown(&mut self) {
        self.render.worker.shutdown(Duration::from_millis(500));
        if !self.doc.is_dirty() || self.close_allowed {
            self.forget_recovery();
        }
    }
}

fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

impl eframe::App for GlintApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.frame_ui(ui);
    }

    fn on_exit(&mut self) {
        self.shutdown();
    }
}
