//! The viewer's A/B tools and statistics panel, driven with egui_kittest by their labels:
//! Snapshot A and the split are display only (no new render, A unchanged while the live image
//! changes; dragging the divider moves it, not the camera), a reference of the image on screen
//! measures RMSE 0 (EXR) or within the 8-bit tolerance (PNG), a reference of another size is
//! a message, and the statistics show nonzero rays per second after a pass.
#![cfg(feature = "gui")]

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use glint::compare::EIGHT_BIT_TOLERANCE;
use glint::viewer::{AppOptions, CompareMode, GlintApp, Side};
use std::path::{Path, PathBuf};
use std::time::Duration;

const SCENE: &str = r#"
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

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("glint-compare-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn open(name: &str, extra_render: &str) -> (Harness<'static, GlintApp>, PathBuf) {
    let dir = temp_dir(name);
    let teapot = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/teapot.obj");
    let text = SCENE
        .replace("TEAPOT", &teapot.display().to_string())
        .replace("spp = 2\n", &format!("spp = 2\n{extra_render}"));
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).expect("write scene");
    let ctx = egui::Context::default();
    let app = GlintApp::new(&ctx, Some(scene), AppOptions::default());
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 900.0))
        .build_ui_state(|ui, app: &mut GlintApp| app.frame_ui(ui), app);
    step_until(&mut h, "the scene to render", converged);
    (h, dir)
}

/// Steps frames (the worker keeps requesting repaints, so `run` would never settle) until
/// `cond` holds; a generous frame limit turns a hang into a failure.
fn step_until(h: &mut Harness<'static, GlintApp>, what: &str, cond: impl Fn(&GlintApp) -> bool) {
    for _ in 0..30_000 {
        h.step();
        if cond(h.state()) {
            return;
        }
        std::thread::sleep(Duration::from_millis(4));
    }
    panic!("timed out waiting for {what}");
}

fn converged(app: &GlintApp) -> bool {
    app.status.as_ref().is_some_and(|s| s.converged) && !app.is_busy()
}

fn steps(h: &mut Harness<'static, GlintApp>, n: usize) {
    for _ in 0..n {
        h.step();
    }
}

/// The metrics are throttled while tiles stream in: wait until they match the image now.
fn settled_metrics(h: &mut Harness<'static, GlintApp>) -> glint::compare::Metrics {
    let updates = h.state().compare.updates;
    step_until(h, "the metrics to update", |a| {
        a.compare.updates > updates || a.compare.metrics.is_some()
    });
    // One more refresh interval so the last tiles are in.
    std::thread::sleep(Duration::from_millis(200));
    steps(h, 3);
    match &h.state().compare.metrics {
        Some(Ok(m)) => *m,
        other => panic!("no metrics: {other:?}"),
    }
}

#[test]
fn snapshot_and_split_are_display_only_and_a_stays_unchanged() {
    let (mut h, _dir) = open("split", "");
    let smooth = h.state().image.linear.clone();
    h.get_by_label("Snapshot A").click();
    steps(&mut h, 2);
    let g = h.state().generation;
    {
        let app = h.state();
        assert_eq!(app.compare.mode, CompareMode::Split);
        assert_eq!(app.compare.snapshot.as_ref().expect("A").pixels, smooth);
    }
    // The live image is A right now: RMSE exactly 0.
    assert_eq!(settled_metrics(&mut h).rmse, 0.0);
    // Moving the split is display only.
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "split position")
        .set_value_accesskit(0.25);
    steps(&mut h, 3);
    let app = h.state();
    assert!((app.compare.split - 0.25).abs() < 1e-6, "{}", app.compare.split);
    assert_eq!(app.generation, g, "the split restarted a render");
    assert_eq!(app.compare.side_at(10.0, 64.0), Side::A);
    assert_eq!(app.compare.side_at(20.0, 64.0), Side::Live);
    // Dragging the divider moves it, not the camera.
    let camera = app.desc.camera.clone();
    let divider = h.get_by_label("split divider").rect().center();
    h.hover_at(divider);
    h.step();
    h.drag_at(divider);
    h.step();
    for k in 1..=5 {
        h.hover_at(divider + egui::vec2(20.0 * k as f32, 0.0));
        h.step();
    }
    h.drop_at(divider + egui::vec2(100.0, 0.0));
    steps(&mut h, 2);
    let app = h.state();
    assert!(
        app.compare.split > 0.3,
        "the divider did not move: {}",
        app.compare.split
    );
    assert_eq!(app.desc.camera, camera, "dragging the divider orbited the camera");
    assert_eq!(app.generation, g, "dragging the divider restarted a render");
    // A flat render changes the live image; A is the smooth one still.
    h.get_by_label("all flat").click();
    let g = h.state().generation;
    step_until(&mut h, "the flat render", |a| a.generation > g && converged(a));
    let app = h.state();
    assert_eq!(app.compare.snapshot.as_ref().expect("A").pixels, smooth, "A changed");
    let changed = smooth.iter().zip(&app.image.linear).filter(|(a, b)| a != b).count();
    assert!(changed > 20, "only {changed} pixels differ between A and live");
    assert_eq!(app.compare.mode, CompareMode::Split);
    let m = settled_metrics(&mut h);
    assert!(m.rmse > 0.0, "{m:?}");
    assert!(h.query_by_label_contains("RMSE vs A").is_some());
    // After a resolution change A no longer fits: a message, not a panic or a stretched A.
    h.get_by_label("width").set_value_accesskit(80.0);
    let g = h.state().generation;
    step_until(&mut h, "the wider render", |a| a.generation > g && converged(a));
    steps(&mut h, 2);
    let problem = h.state().compare_problem().expect("a size message");
    assert!(problem.contains("A is 64x48, the image 80x48"), "{problem}");
    assert!(h.query_by_label_contains("A is 64x48").is_some());
}

#[test]
fn a_reference_of_the_shown_image_measures_zero() {
    let (mut h, dir) = open("reference", "");
    let (w, ht, ev) = {
        let a = h.state();
        (a.image.width, a.image.height, a.image.exposure_ev())
    };
    let linear = h.state().image.linear.clone();
    let exr = dir.join("ref.exr");
    let png = dir.join("ref.png");
    glint::image_io::save_image(&exr, &linear, w, ht, ev).expect("exr");
    glint::image_io::save_image(&png, &linear, w, ht, ev).expect("png");
    for (path, tolerance) in [(&exr, 0.0), (&png, EIGHT_BIT_TOLERANCE)] {
        h.get_by_label("reference path").focus();
        h.step();
        h.get_by_label("reference path")
            .set_text_value_accesskit(&path.display().to_string());
        h.step();
        h.get_by_label("Load reference").click();
        steps(&mut h, 2);
        assert_eq!(h.state().compare.mode, CompareMode::DiffReference);
        let m = settled_metrics(&mut h);
        assert!(
            m.rmse <= tolerance && m.max_abs_diff <= tolerance,
            "{}: {m:?}",
            path.display()
        );
        assert!(h.query_by_label_contains("RMSE vs reference").is_some());
        assert!(h.query_by_label_contains("heat map").is_some());
    }
    // A reference of another size is a message, not a panic.
    let small = dir.join("small.png");
    glint::image_io::save_image(&small, &linear[..32 * 24], 32, 24, ev).expect("small");
    h.get_by_label("reference path").focus();
    h.step();
    h.get_by_label("reference path")
        .set_text_value_accesskit(&small.display().to_string());
    h.step();
    h.get_by_label("Load reference").click();
    steps(&mut h, 4);
    let problem = h.state().compare_problem().expect("a size message");
    assert!(problem.contains("32x24") && problem.contains("64x48"), "{problem}");
    assert!(h.query_by_label_contains("32x24, the image 64x48").is_some());
    // A missing file is an error in the panel; the loaded reference stays.
    let missing = dir.join("missing.exr");
    h.get_by_label("reference path").focus();
    h.step();
    h.get_by_label("reference path")
        .set_text_value_accesskit(&missing.display().to_string());
    h.step();
    h.get_by_label("Load reference").click();
    steps(&mut h, 2);
    let app = h.state();
    assert_eq!(app.compare.reference.as_ref().map(|(p, _)| p.clone()), Some(small));
}

#[test]
fn statistics_show_rays_per_second_after_a_pass() {
    let (mut h, _dir) = open("stats", "");
    steps(&mut h, 2);
    let app = h.state();
    let st = &app.render_stats;
    assert_eq!(st.generation, app.generation);
    assert!(st.first_image_s.is_some_and(|t| t > 0.0), "{st:?}");
    let passes = app.status.as_ref().expect("status").pass_count;
    assert_eq!(st.passes.len(), passes, "one entry per pass");
    let [(_, primary), (_, shadow), ..] = st.rays_per_s();
    assert!(primary > 0.0 && shadow > 0.0, "{:?}", st.rays_per_s());
    // 64x48 pixels at 2 spp, one primary ray per sample, plus the previews' anchors.
    assert!(st.counters.primary >= 64 * 48 * 2);
    let shown = glint::viewer::rate(primary);
    assert!(h.query_by_label(&shown).is_some(), "no label '{shown}'");
    assert!(h.query_by_label("BVH nodes (4-wide)").is_some());
    let nodes = app.scene.as_ref().expect("scene").geometry.bvh_node_count();
    assert!(nodes > 0 && h.query_by_label(&nodes.to_string()).is_some());
}

#[test]
fn statistics_count_pixels_adaptive_sampling_stopped() {
    let (mut h, _dir) = open("adaptive", "adaptive_threshold = 0.2\nadaptive_min_spp = 2\n");
    // Raise the target so adaptive sampling has passes in which to stop pixels.
    h.get_by_label("target spp").set_value_accesskit(16.0);
    let g = h.state().generation;
    step_until(&mut h, "the 16 spp render", |a| a.generation > g && converged(a));
    let s = h.state().status.clone().expect("status");
    let (stopped, total) = s.pixels_stopped.expect("counted with adaptive sampling");
    assert_eq!(total, 64 * 48);
    // The flat background converges at once: many pixels stop, the edges do not.
    assert!(stopped > total / 4 && stopped < total, "{stopped} of {total}");
    assert!(h.query_by_label_contains(&format!("({stopped} of {total})")).is_some());
}
