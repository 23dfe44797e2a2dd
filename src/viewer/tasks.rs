//! Work the viewer runs off the UI thread: building scenes (reading OBJ files, building
//! BVHs), the native file dialog, exports and "render final". Each is a thread that reports
//! back over a channel and wakes the UI; nothing here is ever joined by the UI.

use super::document::Edit;
use crate::scene::{EditRevisions, Scene, SceneBuilder, SceneSource};
use crate::scene_desc::SceneDesc;
use crate::tracer::render::{RenderOptions, render_image};
use crate::tracer::worker::Wake;
use glam::Vec3;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// A build request: an edited description, or a file to open. (Sent once per edit, moved
/// not copied: boxing the large variant would buy nothing.)
#[allow(clippy::large_enum_variant)]
pub enum BuildRequest {
    Edit {
        id: u64,
        desc: SceneDesc,
        source: SceneSource,
        /// What changed since the previous request: camera edits alone try moving the camera
        /// of the last built scene ([`SceneBuilder::with_camera`], which builds anew where
        /// anything else differs, such as a skipped request's edit).
        edits: Vec<Edit>,
        /// The document's edit counters, given to the built scene
        /// ([`Scene::revisions`]): what tells the re-shading cache which materials and
        /// lights to look at.
        revisions: Arc<EditRevisions>,
    },
    Open {
        id: u64,
        path: PathBuf,
        /// The viewport's physical size and divider, to fit the file's render to it.
        pixel_rule: Option<super::viewport::PixelRule>,
    },
}

/// A finished build: the description and source it came from, and the scene or the error.
pub struct Built {
    pub id: u64,
    /// Set for opened files.
    pub opened: Option<PathBuf>,
    pub result: Result<(SceneDesc, SceneSource, Scene), String>,
    pub seconds: f64,
    /// The viewport fit an opened file was built with (its description keeps its own size).
    pub fit: Option<super::viewport::ViewportFit>,
}

/// The thread that owns the [`SceneBuilder`] (and its mesh cache).
pub struct BuildThread {
    tx: Sender<BuildRequest>,
    rx: Receiver<Built>,
    /// When the oldest unanswered request was sent (for the "building" indicator).
    pub busy_since: Option<Instant>,
    /// The mesh file being read and the fraction read, while a build loads one.
    pub loading: Arc<Mutex<Option<(String, f64)>>>,
}

/// A builder that reports mesh-reading progress into `loading` and wakes the UI.
fn reporting_builder(loading: &Arc<Mutex<Option<(String, f64)>>>, wake: &Wake) -> SceneBuilder {
    let (loading, wake) = (loading.clone(), wake.clone());
    let mut b = SceneBuilder::default();
    b.load_progress = Some(Arc::new(move |path: &Path, fraction: f64| {
        let name = path
            .file_name()
            .map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
        if let Ok(mut l) = loading.lock() {
            *l = (fraction < 1.0).then_some((name, fraction));
        }
        wake();
    }));
    b
}

impl BuildThread {
    pub fn spawn(wake: Wake) -> Self {
        let (tx, req_rx) = channel::<BuildRequest>();
        let (done_tx, rx) = channel();
        let loading = Arc::new(Mutex::new(None));
        let thread_loading = loading.clone();
        let _ = std::thread::Builder::new().name("glint-build".into()).spawn(move || {
            let fresh = || reporting_builder(&thread_loading, &wake);
            let mut builder = fresh();
            // The last scene built from an edit, which a camera edit moves the camera of.
            let mut last: Option<LastBuild> = None;
            while let Ok(mut req) = req_rx.recv() {
                // Only the newest edit matters (a camera edit after skipped ones still builds
                // anew: `with_camera` compares the descriptions); an open is never skipped.
                while let Ok(next) = req_rx.try_recv() {
                    if matches!(req, BuildRequest::Open { .. }) && matches!(next, BuildRequest::Edit { .. }) {
                        let built = build(&mut builder, &mut last, req, &fresh);
                        if done_tx.send(built).is_err() {
                            return;
                        }
                    }
                    req = next;
                }
                let built = build(&mut builder, &mut last, req, &fresh);
                if let Ok(mut l) = thread_loading.lock() {
                    *l = None;
                }
                if done_tx.send(built).is_err() {
                    return;
                }
                wake();
            }
        });
        Self {
            tx,
            rx,
            busy_since: None,
            loading,
        }
    }

    pub fn send(&mut self, req: BuildRequest) {
        self.busy_since.get_or_insert_with(Instant::now);
        let _ = self.tx.send(req);
    }

    pub fn try_recv(&mut self) -> Option<Built> {
        self.rx.try_recv().ok()
    }
}

/// A scene an edit request built, with the description and source it was built from: a
/// camera edit moves its camera ([`SceneBuilder::with_camera`], which checks that nothing
/// else differs).
type LastBuild = (Scene, SceneDesc, SceneSource);

/// Builds, containing a panic in the builder (a bug, never user input) as an error; the
/// builder's caches are dropped in that case. `last` is what the previous edit request built
/// (None after an error), kept for the next camera edit.
fn build(
    builder: &mut SceneBuilder,
    last: &mut Option<LastBuild>,
    req: BuildRequest,
    fresh: &dyn Fn() -> SceneBuilder,
) -> Built {
    let id = match &req {
        BuildRequest::Edit { id, .. } | BuildRequest::Open { id, .. } => *id,
    };
    let prev = last.take();
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        build_unchecked(builder, prev.as_ref(), req)
    })) {
        Ok(b) => {
            if b.opened.is_none() {
                *last = b
                    .result
                    .as_ref()
                    .ok()
                    .map(|(d, src, s)| (s.clone(), d.clone(), src.clone()));
            }
            b
        }
        Err(_) => {
            *builder = fresh();
            Built {
                id,
                opened: None,
                result: Err("building the scene panicked (a bug); the previous scene is kept".into()),
                seconds: 0.0,
                fit: None,
            }
        }
    }
}

fn build_unchecked(builder: &mut SceneBuilder, prev: Option<&LastBuild>, req: BuildRequest) -> Built {
    let start = Instant::now();
    let mut fit = None;
    let (id, opened, result) = match req {
        BuildRequest::Edit {
            id,
            desc,
            source,
            edits,
            revisions,
        } => {
            let moved = match prev {
                Some((s, d, src)) if edits.iter().all(Edit::is_camera) => {
                    builder.with_camera((s, d, src), &desc, &source)
                }
                _ => None,
            };
            let r = moved
                .unwrap_or_else(|| builder.build(&desc, &source))
                .map(|s| {
                    let s = Scene {
                        revisions: Some(revisions),
                        ..s
                    };
                    (desc, source, s)
                })
                .map_err(|e| e.to_string());
            (id, None, r)
        }
        BuildRequest::Open { id, path, pixel_rule } => {
            let r = SceneSource::read(&path)
                .and_then(|(desc, source)| {
                    fit = pixel_rule.and_then(|rule| super::viewport::fit_desc(&desc, rule));
                    let fitted = super::viewport::apply(&desc, fit.as_ref());
                    builder.build(&fitted, &source).map(|s| (desc, source, s))
                })
                .map_err(|e| e.to_string());
            (id, Some(path), r)
        }
    };
    Built {
        id,
        opened,
        result,
        seconds: start.elapsed().as_secs_f64(),
        fit,
    }
}

/// A background job with progress in [0, 1] and a final message.
pub struct Task {
    pub label: String,
    progress: Arc<AtomicU64>,
    done: Arc<Mutex<Option<Result<String, String>>>>,
    pub started: Instant,
}

impl Task {
    fn spawn(
        label: String,
        wake: Wake,
        work: impl FnOnce(&(dyn Fn(f64) + Sync)) -> Result<String, String> + Send + 'static,
    ) -> Task {
        let progress = Arc::new(AtomicU64::new(0f64.to_bits()));
        let done = Arc::new(Mutex::new(None));
        let (p, d) = (progress.clone(), done.clone());
        let _ = std::thread::Builder::new().name("glint-task".into()).spawn(move || {
            let report = |f: f64| p.store(f.clamp(0.0, 1.0).to_bits(), Ordering::Relaxed);
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(&report)))
                .unwrap_or_else(|_| Err("the task panicked".into()));
            if let Ok(mut slot) = d.lock() {
                *slot = Some(result);
            }
            wake();
        });
        Task {
            label,
            progress,
            done,
            started: Instant::now(),
        }
    }

    pub fn progress(&self) -> f64 {
        f64::from_bits(self.progress.load(Ordering::Relaxed))
    }

    /// The result once finished (taken once).
    pub fn take_result(&self) -> Option<Result<String, String>> {
        self.done.lock().ok()?.take()
    }
}

/// Writes the current accumulation (linear display values) as PNG or EXR.
pub fn export_current(path: PathBuf, linear: Vec<Vec3>, width: u32, height: u32, exposure_ev: f32, wake: Wake) -> Task {
    Task::spawn(format!("export {}", path.display()), wake, move |_| {
        crate::image_io::save_image(&path, &linear, width, height, exposure_ev).map_err(|e| e.to_string())?;
        Ok(format!("exported {}", path.display()))
    })
}

/// Settings of a final render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FinalSettings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub threads: usize,
}

/// Renders `desc` at `settings` exactly as `glint render` does (a fresh builder, the
/// headless schedule, `save_image` of the film's linear image), so the PNG is byte-identical.
pub fn render_final(
    desc: &SceneDesc,
    source: &SceneSource,
    settings: FinalSettings,
    path: PathBuf,
    wake: Wake,
) -> Task {
    let mut desc = desc.clone();
    desc.render.width = settings.width;
    desc.render.height = settings.height;
    desc.render.spp = settings.spp;
    let source = source.clone();
    Task::spawn(format!("render final {}", path.display()), wake, move |progress| {
        let scene = SceneBuilder::default()
            .build(&desc, &source)
            .map_err(|e| e.to_string())?;
        let opts = RenderOptions {
            threads: settings.threads,
            ..Default::default()
        };
        let out = render_image(&scene, &opts, progress);
        let s = &scene.settings;
        crate::image_io::save_image(&path, &out.film.linear_image(), s.width, s.height, s.exposure_ev)
            .map_err(|e| e.to_string())?;
        Ok(format!(
            "rendered {} ({}x{}, {} spp) in {:.1} s",
            path.display(),
            s.width,
            s.height,
            s.spp,
            out.seconds
        ))
    })
}

/// Where autosaved edits go: `$GLINT_RECOVERY_DIR`, else `$XDG_STATE_HOME/glint`, else
/// `~/.local/state/glint`.
pub fn default_recovery_dir() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("GLINT_RECOVERY_DIR") {
        return Some(PathBuf::from(d));
    }
    if let Some(d) = std::env::var_os("XDG_STATE_HOME") {
        return Some(PathBuf::from(d).join("glint"));
    }
    std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/state/glint"))
}

/// The recovery file inside `dir`.
pub fn recovery_file(dir: &Path) -> PathBuf {
    dir.join("recovery.toml")
}

/// First line of a recovery file: the scene it was edited from (relative mesh paths resolve
/// against that file's folder).
const RECOVERY_HEADER: &str = "# glint recovery of: ";

/// Files File > Open Recent lists.
pub const RECENT_FILES: usize = 8;

/// The recently opened or saved files kept in `dir` (the recovery folder), newest first;
/// unreadable or missing lists are empty.
pub fn read_recent(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_to_string(dir.join("recent.txt"))
        .map(|t| {
            t.lines()
                .filter(|l| !l.trim().is_empty())
                .map(PathBuf::from)
                .take(RECENT_FILES)
                .collect()
        })
        .unwrap_or_default()
}

/// `path` put first in `recent` (once, absolute), the list cut to [`RECENT_FILES`] and
/// written to `dir` atomically.
pub fn remember_recent(dir: &Path, recent: &mut Vec<PathBuf>, path: &Path) -> std::io::Result<()> {
    let path = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    recent.retain(|p| *p != path);
    recent.insert(0, path);
    recent.truncate(RECENT_FILES);
    std::fs::create_dir_all(dir)?;
    let text: String = recent.iter().map(|p| format!("{}\n", p.display())).collect();
    crate::atomic_file::write_atomically(&dir.join("recent.txt"), text.as_bytes())
}

/// Autosaves `desc` (edited from `source`) atomically.
pub fn write_recovery(dir: &Path, desc: &SceneDesc, source: &SceneSource) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let text = format!(
        "{RECOVERY_HEADER}{}\n{}",
        source.file.display(),
        crate::scene_desc::scene_to_toml(desc)
    );
    crate::atomic_file::write_atomically(&recovery_file(dir), text.as_bytes())
}

/// A recovery file left by a viewer that did not exit cleanly: the description and the
/// scene file it was edited from.
pub fn read_recovery(dir: &Path) -> Option<(SceneDesc, PathBuf)> {
    let path = recovery_file(dir);
    let text = std::fs::read_to_string(&path).ok()?;
    let original = text.lines().next()?.strip_prefix(RECOVERY_HEADER)?.to_string();
    let desc = crate::scene_desc::parse_scene_str(&text, &path).ok()?;
    Some((desc, PathBuf::from(original)))
}

pub fn remove_recovery(dir: &Path) {
    let _ = std::fs::remove_file(recovery_file(dir));
}

#[cfg(test)]
mod load_progress_tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;

    #[test]
    fn reading_a_mesh_reports_progress_to_the_ui() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/test-scratch/load_progress");
        std::fs::create_dir_all(&dir).expect("dir");
        // A mesh big enough to be read in several progress steps.
        let mut obj = String::new();
        for i in 0..60_000 {
            let x = i as f32 * 1e-3;
            obj += &format!("v {x} 0 0\nv {x} 1 0\nv {x} 0 1\nf -3 -2 -1\n");
        }
        std::fs::write(dir.join("big.obj"), obj).expect("obj");
        let scene = "[camera]\nposition = [0.0, 0.0, 5.0]\nlook_at = [0.0, 0.0, 0.0]\n[[materials]]\nname = \"m\"\n[[objects]]\nkind = \"mesh\"\npath = \"big.obj\"\nmaterial = \"m\"\n";
        std::fs::write(dir.join("scene.toml"), scene).expect("scene");
        // Record what the UI would see each time it is woken.
        type Report = Option<(String, f64)>;
        type Loading = Arc<Mutex<Report>>;
        let seen: Arc<Mutex<Vec<Report>>> = Arc::default();
        let slot: Arc<Mutex<Option<Loading>>> = Arc::default();
        let wakes = Arc::new(AtomicUsize::new(0));
        let (seen2, slot2, wakes2) = (seen.clone(), slot.clone(), wakes.clone());
        let wake: Wake = Arc::new(move || {
            wakes2.fetch_add(1, Ordering::Relaxed);
            if let Some(loading) = slot2.lock().ok().and_then(|s| s.clone()) {
                let now = loading.lock().ok().and_then(|l| l.clone());
                seen2.lock().expect("seen").push(now);
            }
        });
        let mut builds = BuildThread::spawn(wake);
        *slot.lock().expect("slot") = Some(builds.loading.clone());
        builds.send(BuildRequest::Open {
            id: 1,
            path: dir.join("scene.toml"),
            pixel_rule: None,
        });
        let start = Instant::now();
        let built = loop {
            if let Some(b) = builds.try_recv() {
                break b;
            }
            // A hang guard (the build thread died), not a speed assertion.
            assert!(start.elapsed().as_secs() < 600, "the build never finished");
            std::thread::sleep(std::time::Duration::from_millis(5));
        };
        assert!(built.result.is_ok(), "{:?}", built.result.err());
        let seen = seen.lock().expect("seen");
        let partial: Vec<f64> = seen
            .iter()
            .flatten()
            .filter(|(f, _)| f == "big.obj")
            .map(|(_, x)| *x)
            .collect();
        assert!(partial.len() >= 3, "expected several progress reports, saw {seen:?}");
        assert!(partial.windows(2).all(|w| w[0] <= w[1]) && partial.iter().all(|&x| (0.0..1.0).contains(&x)));
        assert!(
            builds.loading.lock().expect("loading").is_none(),
            "progress is cleared once built"
        );
    }
}
