//! What the viewer's kittest suites share: a fresh temporary folder, a harness on a scene
//! file, and stepping frames until a condition holds (the worker keeps requesting repaints,
//! so `Harness::run` would never settle).
#![allow(dead_code)] // each suite uses the part it needs

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use glint::viewer::dialogs::FileDialogs;
use glint::viewer::{AppOptions, GlintApp, PixelSize};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A file dropped on the window (egui hands the app a trait object).
#[derive(Debug)]
pub struct Dropped(pub PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &Path {
        &self.0
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

/// A red ball and a smooth teapot under one point light, small and quick to converge.
pub const BALL_AND_TEAPOT: &str = r#"
[camera]
position = [0.0, 1.2, 5.0]
look_at = [0.0, 0.6, 0.0]
vfov_deg = 40.0
[render]
width = 64
height = 48
spp = 2
max_depth = 2
background = [0.1, 0.1, 0.15]
[[materials]]
name = "red"
albedo = [0.8, 0.1, 0.1]
[[materials]]
name = "pot"
albedo = [0.7, 0.7, 0.7]
[[lights]]
kind = "point"
position = [2.0, 4.0, 4.0]
intensity = 30.0
[[objects]]
kind = "sphere"
name = "ball"
center = [-0.9, 0.5, 0.0]
radius = 0.5
material = "red"
[[objects]]
kind = "mesh"
name = "teapot"
path = "TEAPOT"
material = "pot"
shading = "smooth"
translate = [0.8, 0.0, 0.0]
scale = 0.4
"#;

/// Writes [`BALL_AND_TEAPOT`] (its teapot from the repository's assets, `extra_render` lines
/// added to `[render]`) into `dir` as `scene.toml`.
pub fn write_ball_and_teapot(dir: &Path, extra_render: &str) -> PathBuf {
    let teapot = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/teapot.obj");
    let text = BALL_AND_TEAPOT
        .replace("TEAPOT", &teapot.display().to_string())
        .replace("spp = 2\n", &format!("spp = 2\n{extra_render}"));
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).expect("write scene");
    p
}

/// An empty folder under the system's temporary directory, unique to this test process.
pub fn temp_dir(suite: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("glint-{suite}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// The viewer on `scene`, in a 1280x900 window, without recovery files, rendering at the
/// scene's resolution (the suites' scenes are small, so they converge quickly).
pub fn harness(scene: &Path) -> Harness<'static, GlintApp> {
    harness_with(scene, PixelSize::Scene)
}

/// [`harness`] with the viewport's resolution following its size by `pixel_size`.
pub fn harness_with(scene: &Path, pixel_size: PixelSize) -> Harness<'static, GlintApp> {
    let ctx = egui::Context::default();
    let options = AppOptions {
        pixel_size,
        file_dialogs: FileDialogs::Builtin,
        ..Default::default()
    };
    let app = GlintApp::new(&ctx, Some(scene.to_path_buf()), options);
    Harness::builder()
        .with_size(egui::vec2(1280.0, 900.0))
        .build_ui_state(|ui, app: &mut GlintApp| app.frame_ui(ui), app)
}

/// Chooses `path` in Glint's file picker, which must be open: types it into the picker's file
/// name field and presses its Open or Save button.
pub fn pick(h: &mut Harness<'static, GlintApp>, path: &Path) {
    // The click opens the picker; a new window shows from its second frame.
    for _ in 0..3 {
        h.step();
    }
    h.get_by_label("file name").focus();
    h.step();
    h.get_by_label("file name")
        .set_text_value_accesskit(&path.display().to_string());
    h.step();
    let button = if h.query_by_label("Open file").is_some() {
        "Open file"
    } else {
        "Save file"
    };
    h.get_by_label(button).click();
    h.step();
    h.step();
    assert!(h.state().dialogs.picker.is_none(), "the picker took {}", path.display());
}

/// Steps frames until `cond` holds; a generous frame limit turns a hang into a failure.
pub fn step_until(h: &mut Harness<'static, GlintApp>, what: &str, cond: impl Fn(&GlintApp) -> bool) {
    for _ in 0..30_000 {
        h.step();
        if cond(h.state()) {
            return;
        }
        std::thread::sleep(Duration::from_millis(4));
    }
    panic!("timed out waiting for {what}");
}

/// The render reached its target and nothing is building or running.
pub fn converged(app: &GlintApp) -> bool {
    app.render.status.as_ref().is_some_and(|s| s.converged) && !app.render.is_busy()
}
