//! Interaction tests of the viewer with egui_kittest, driving widgets by their labels: edits
//! re-render with the new values, flat/smooth switches the tracer's scene and the image,
//! exports and final renders write the right files, undo restores, and broken input (a bad
//! scene file, a render-thread panic) shows an error (in red, in the log, as a toast) while
//! the last good scene stays; a glTF
//! or OBJ model (opened, or dropped on the window) opens as a scene made for it, and Save
//! leaves the model untouched; the render's resolution follows the viewport's size and the
//! pixel size, and the final render's frame fits in it.

use crate::support::viewer_harness::{Dropped, converged, harness, harness_with, pick, step_until};

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use glint::scene_desc::ShadingOverride;
use glint::viewer::{AppOptions, GlintApp};
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn temp_dir(name: &str) -> PathBuf {
    crate::support::viewer_harness::temp_dir("viewer", name)
}

fn write_scene(dir: &Path) -> PathBuf {
    crate::support::viewer_harness::write_ball_and_teapot(dir, "")
}

fn open(name: &str) -> (Harness<'static, GlintApp>, PathBuf) {
    let dir = temp_dir(name);
    let scene = write_scene(&dir);
    let mut h = harness(&scene);
    step_until(&mut h, "the scene to render", converged);
    (h, dir)
}

/// Whether the file picker is open to choose where something is saved.
fn asks_where_to_save(app: &GlintApp) -> bool {
    app.dialogs
        .picker
        .as_ref()
        .is_some_and(|p| p.mode == glint::viewer::file_picker::PickMode::Save)
}

/// The linear colour shown at the projection of world point `p`.
fn shown_at(app: &GlintApp, p: glam::Vec3) -> glam::Vec3 {
    let cam = app.render.scene.as_ref().expect("scene").camera;
    let (x, y) = cam.project(p).expect("in view");
    app.render.image.linear[y as usize * app.render.image.width as usize + x as usize]
}

#[test]
fn changing_a_material_colour_renders_the_new_colour() {
    let (mut h, _dir) = open("colour");
    let ball = glam::Vec3::new(-0.9, 0.5, 0.0);
    let before = shown_at(h.state(), ball);
    assert!(before.x > 2.0 * before.y, "the ball starts red: {before}");
    h.get_by_label("red").click();
    h.step();
    let old_gen = h.state().render.generation;
    h.get_by_label("albedo green").set_value_accesskit(0.9);
    h.get_by_label("albedo red").set_value_accesskit(0.05);
    step_until(&mut h, "the edit to render", |a| {
        a.render.generation > old_gen && converged(a)
    });
    let app = h.state();
    let want = glam::Vec3::new(0.05, 0.9, 0.1);
    assert!(
        (glam::Vec3::from(app.doc.desc().materials[0].albedo) - want)
            .abs()
            .max_element()
            < 1e-4
    );
    let scene = app.render.scene.as_ref().expect("scene");
    assert_eq!(
        scene.materials[0].albedo,
        glam::Vec3::from(app.doc.desc().materials[0].albedo)
    );
    let after = shown_at(app, ball);
    assert!(after.y > 2.0 * after.x, "the ball is now green: {after}");
    assert!(
        h.state().title().starts_with("* "),
        "unsaved edit marked: {}",
        h.state().title()
    );
}

#[test]
fn flat_smooth_switch_changes_the_scene_and_the_image() {
    let (mut h, _dir) = open("shading");
    let smooth_image = h.state().render.image.linear.clone();
    assert_eq!(
        h.state().render.scene.as_ref().expect("scene").object_smooth,
        vec![false, true]
    );
    h.get_by_label("all flat").click();
    let g = h.state().render.generation;
    step_until(&mut h, "the flat render", |a| a.render.generation > g && converged(a));
    let app = h.state();
    assert_eq!(app.doc.desc().render.shading, ShadingOverride::Flat);
    assert_eq!(
        app.render.scene.as_ref().expect("scene").object_smooth,
        vec![false, false]
    );
    let flat_image = app.render.image.linear.clone();
    let changed = smooth_image.iter().zip(&flat_image).filter(|(a, b)| a != b).count();
    assert!(changed > 20, "only {changed} pixels changed between smooth and flat");
    // The keyboard shortcut cycles to "all smooth".
    h.key_press(egui::Key::S);
    let g = h.state().render.generation;
    step_until(&mut h, "the smooth render", |a| a.render.generation > g && converged(a));
    let app = h.state();
    assert_eq!(app.doc.desc().render.shading, ShadingOverride::Smooth);
    assert_eq!(
        app.render.scene.as_ref().expect("scene").object_smooth,
        vec![true, true]
    );
    // The sphere is unaffected by shading, and the teapot smooth again: the image returns.
    assert_eq!(app.render.image.linear, smooth_image);
}

#[test]
fn export_writes_a_valid_png_of_the_current_image() {
    let (mut h, dir) = open("export");
    let out = dir.join("current.png");
    h.get_by_label("Export Image…").click();
    pick(&mut h, &out);
    step_until(&mut h, "the export", |a| a.tasks_running() == 0 && out.exists());
    let bytes = std::fs::read(&out).expect("png written");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let (w, hgt, px) = glint::image_io::load_linear_image(&out).expect("png decodes");
    assert_eq!((w, hgt), (64, 48));
    let app = h.state();
    // 8-bit sRGB round trip of what is on screen.
    for (a, b) in px.iter().zip(&app.render.image.linear) {
        assert!((*a - b.clamp(glam::Vec3::ZERO, glam::Vec3::ONE)).abs().max_element() < 0.01);
    }
}

#[test]
fn undo_restores_the_previous_value_and_redo_reapplies() {
    let (mut h, _dir) = open("undo");
    h.get_by_label("ball").click();
    h.step();
    h.get_by_label("radius").set_value_accesskit(0.8);
    let g = h.state().render.generation;
    step_until(&mut h, "the bigger ball", |a| a.render.generation > g && converged(a));
    let big = h.state().render.image.linear.clone();
    assert_eq!(h.state().doc.desc().objects[0].radius, Some(0.8));
    h.get_by_label("Undo").click();
    let g = h.state().render.generation;
    step_until(&mut h, "the undone render", |a| a.render.generation > g && converged(a));
    assert_eq!(h.state().doc.desc().objects[0].radius, Some(0.5));
    assert_eq!(
        h.state().render.scene.as_ref().expect("scene").geometry.spheres[0].radius,
        0.5
    );
    assert!(
        !h.state().doc.is_dirty(),
        "undo back to the saved state clears the marker"
    );
    h.key_press_modifiers(egui::Modifiers::COMMAND | egui::Modifiers::SHIFT, egui::Key::Z);
    let g = h.state().render.generation;
    step_until(&mut h, "the redone render", |a| a.render.generation > g && converged(a));
    assert_eq!(h.state().doc.desc().objects[0].radius, Some(0.8));
    assert_eq!(h.state().render.image.linear, big);
}

#[test]
fn opening_a_bad_scene_shows_the_error_and_keeps_the_old_one() {
    let (mut h, dir) = open("bad");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[camera]\nposition = [0.0, 1.0]\nlook_at = \"here\"\n").expect("write");
    let desc = h.state().doc.desc().clone();
    let scene = h.state().render.scene.clone().expect("scene");
    h.get_by_label("Open…").click();
    pick(&mut h, &bad);
    step_until(&mut h, "the error", |a| a.error.is_some());
    h.step();
    h.step();
    // The message is on screen, naming the file and the field: under the file bar, in the
    // Log panel and as a toast over the viewport.
    let shown = h.query_all_by_label_contains("could not open").count();
    assert!(shown >= 3, "the error is shown {shown} times");
    let err = h.state().error.clone().expect("error");
    assert!(err.contains("bad.toml") && err.contains("camera.look_at"), "{err}");
    let logged = h.state().log.entries.last().cloned().expect("a log entry");
    assert_eq!(logged.level, glint::viewer::Level::Error);
    assert_eq!(logged.text, err);
    let app = h.state();
    assert_eq!(*app.doc.desc(), desc);
    assert!(Arc::ptr_eq(app.render.scene.as_ref().expect("scene"), &scene));
    // An invalid edit (a zero-length up vector) also keeps the last good scene.
    h.get_by_label("up y").set_value_accesskit(0.0);
    step_until(&mut h, "the validation error", |a| {
        a.error.as_deref().is_some_and(|e| e.contains("camera.up"))
    });
    assert!(Arc::ptr_eq(h.state().render.scene.as_ref().expect("scene"), &scene));
}

#[test]
fn render_thread_panic_shows_an_error_and_the_viewer_recovers() {
    let (mut h, _dir) = open("panic");
    let mut broken = (**h.state().render.scene.as_ref().expect("scene")).clone();
    broken.slot_material.clear();
    h.state_mut().render_snapshot(broken);
    step_until(&mut h, "the render error", |a| {
        a.error.as_deref().is_some_and(|e| e.contains("panicked"))
    });
    h.get_by_label("ball").click();
    h.step();
    h.get_by_label("radius").set_value_accesskit(0.6);
    let g = h.state().render.generation;
    step_until(&mut h, "a good render", |a| a.render.generation > g && converged(a));
    assert!(h.state().error.is_none());
}

#[test]
fn final_render_png_is_byte_identical_to_glint_render() {
    let (mut h, dir) = open("final");
    let out = dir.join("final.png");
    h.get_by_label("Render Final…").click();
    // The dialog shows from its second frame.
    for _ in 0..3 {
        h.step();
    }
    h.get_by_label("final width").set_value_accesskit(40.0);
    h.get_by_label("final height").set_value_accesskit(30.0);
    h.get_by_label("final spp").set_value_accesskit(3.0);
    h.step();
    h.get_by_label("Choose…").click();
    pick(&mut h, &out);
    assert_eq!(h.state().final_path, out, "the dialog shows where it will write");
    h.get_by_label("Render to file").click();
    step_until(&mut h, "the final render", |a| a.tasks_running() == 0 && out.exists());
    assert!(h.state().error.is_none(), "{:?}", h.state().error);
    let cli_out = dir.join("cli.png");
    let args = glint::cli::RenderArgs {
        scene: dir.join("scene.toml"),
        output: cli_out.clone(),
        width: Some(40),
        height: Some(30),
        spp: Some(3),
        threads: None,
        seed: None,
        exposure_ev: None,
        adaptive_threshold: None,
        adaptive_min_spp: None,
        adaptive_radius: None,
        stats: None,
        quiet: true,
        view: None,
        reference: None,
        integrator: None,
    };
    glint::cli::run_render(&args).expect("glint render");
    assert_eq!(
        std::fs::read(&out).expect("final"),
        std::fs::read(&cli_out).expect("cli")
    );
}

#[test]
fn recovery_file_is_offered_and_restores_the_edits() {
    let dir = temp_dir("recovery");
    let scene = write_scene(&dir);
    let rec = dir.join("state");
    let (mut desc, source) = glint::scene::SceneSource::read(&scene).expect("scene");
    desc.materials[0].albedo = [0.1, 0.2, 0.9];
    glint::viewer::write_recovery(&rec, &desc, &source).expect("autosave");
    let ctx = egui::Context::default();
    let app = GlintApp::new(
        &ctx,
        Some(scene.clone()),
        AppOptions {
            recovery_dir: Some(rec.clone()),
            pixel_size: glint::viewer::PixelSize::Scene,
            ..Default::default()
        },
    );
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 900.0))
        .build_ui_state(|ui, app: &mut GlintApp| app.frame_ui(ui), app);
    step_until(&mut h, "the scene", |a| a.render.scene.is_some());
    h.step();
    h.get_by_label("Recover").click();
    step_until(&mut h, "the recovered render", |a| {
        a.doc.desc().materials[0].albedo == [0.1, 0.2, 0.9] && converged(a)
    });
    assert!(h.state().doc.is_dirty());
    assert!(h.state().title().starts_with("* "));
    // Saving clears the recovery file.
    h.get_by_label("Save").click();
    h.step();
    assert!(!h.state().doc.is_dirty());
    assert!(!glint::viewer::recovery_file(&rec).exists());
}

#[test]
fn focusing_on_a_surface_and_switching_the_view_re_render() {
    let (mut h, _dir) = open("focus_view");
    // Focus on the ball: the focal plane moves to the hit's distance along the optical axis.
    let ball = glam::Vec3::new(-0.9, 0.5, 0.0);
    let (fx, fy, cam) = {
        let cam = h.state().render.scene.as_ref().expect("scene").camera;
        let (x, y) = cam.project(ball).expect("in view");
        (x, y, cam)
    };
    h.state_mut().focus_at(fx, fy);
    let focus = h.state().doc.desc().camera.focus_distance.expect("focus set");
    // The ball's front surface is 0.5 nearer than its centre along the view ray.
    let centre_depth = (ball - cam.position).dot(cam.forward);
    assert!(
        focus < centre_depth && focus > centre_depth - 0.6,
        "focus {focus} vs centre {centre_depth}"
    );
    // Switching to the normals view renders normals: the ball's centre faces the camera.
    let old_gen = h.state().render.generation;
    h.get_by_label("normals").click();
    h.step();
    assert_eq!(h.state().doc.desc().render.view, glint::scene_desc::View::Normals);
    step_until(&mut h, "the normals view", |a| {
        a.render.generation > old_gen && converged(a)
    });
    let shown = shown_at(h.state(), ball);
    let n = (shown * 2.0 - glam::Vec3::ONE).normalize();
    assert!(n.dot(-cam.forward) > 0.8, "normal shown {n}");
}

/// The path-tracing controls edit the scene and re-render it: the integrator switch, a
/// material turned into a rough, half-metallic, single-sided metal and made emissive, and a
/// constant sky with its intensity.
#[test]
fn path_tracing_controls_edit_the_scene_and_re_render() {
    use glint::scene_desc::{Integrator, MaterialKind};
    let (mut h, _dir) = open("path");
    // Tall enough for a metal's inspector and the environment section below it unscrolled.
    h.set_size(egui::vec2(1280.0, 1200.0));
    let old_gen = h.state().render.generation;
    h.get_by_label("path").click();
    step_until(&mut h, "the path render", |a| {
        a.render.generation > old_gen && converged(a)
    });
    assert_eq!(h.state().doc.desc().render.integrator, Integrator::Path);
    assert_eq!(
        h.state().render.scene.as_ref().expect("scene").settings.integrator,
        Integrator::Path
    );
    h.get_by_label("red").click();
    h.step();
    h.get_by_label("metal").click();
    h.step();
    h.get_by_label("roughness").set_value_accesskit(0.4);
    h.get_by_label("metallic").set_value_accesskit(0.5);
    h.get_by_label("double-sided").click();
    h.get_by_label("emissive").click();
    h.step();
    h.get_by_label("emission green").set_value_accesskit(3.0);
    h.get_by_label("colour").click();
    h.step();
    h.get_by_label("sky intensity").set_value_accesskit(2.0);
    let old_gen = h.state().render.generation;
    step_until(&mut h, "the edits to render", |a| {
        a.render.generation > old_gen && converged(a)
    });
    let app = h.state();
    let m = &app.doc.desc().materials[0];
    assert_eq!(m.kind, MaterialKind::Metal);
    assert!((m.roughness - 0.4).abs() < 1e-6, "{}", m.roughness);
    assert_eq!((m.metallic, m.double_sided), (Some(0.5), Some(false)));
    assert_eq!(m.emission.map(|e| e[1]), Some(3.0));
    let env = app.doc.desc().environment.as_ref().expect("an environment");
    assert!(env.color.is_some() && env.intensity == 2.0);
    let scene = app.render.scene.as_ref().expect("scene");
    assert!(scene.materials[0].is_emissive() && scene.environment.is_some());
    assert_eq!(scene.materials[0].metallic, 0.5, "a metal blended with its coat");
    assert!(!scene.emitters.is_empty(), "the emissive ball is a light");
    assert!(app.render.image.linear.iter().all(|c| c.is_finite()));
}

/// The menu bar drives the same actions as the panels and keys: Render > Path tracing switches
/// the integrator, View > a diagnostic view and the number keys switch the view, Edit > Undo
/// takes the edit back, and Help > Keyboard shortcuts opens the sheet.
#[test]
fn menus_and_shortcuts_act_on_the_scene() {
    use glint::scene_desc::{Integrator, View};
    let (mut h, _dir) = open("menus");
    h.get_by_label("Render").click();
    steps(&mut h, 3);
    h.get_by_label("Path tracing").click();
    steps(&mut h, 3);
    assert_eq!(h.state().doc.desc().render.integrator, Integrator::Path);
    h.get_by_label("View").click();
    steps(&mut h, 3);
    // An item's label ends with its shortcut ("Normals" then "2").
    h.get_by_label_contains("Normals").click();
    steps(&mut h, 3);
    assert_eq!(h.state().doc.desc().render.view, View::Normals);
    h.key_press(egui::Key::Num5);
    steps(&mut h, 3);
    assert_eq!(h.state().doc.desc().render.view, View::ALL[4]);
    // Let the edits settle into the history, then undo the last one.
    h.step();
    h.get_by_label("Edit").click();
    steps(&mut h, 3);
    // The file bar has an Undo button too; the menu's item is the last one drawn.
    h.get_all_by_label_contains("Undo")
        .last()
        .expect("the menu's Undo")
        .click();
    steps(&mut h, 3);
    assert_eq!(
        h.state().doc.desc().render.view,
        View::Normals,
        "undo takes the key's edit back"
    );
    h.get_by_label("Help").click();
    steps(&mut h, 3);
    h.get_by_label_contains("Keyboard shortcuts").click();
    steps(&mut h, 3);
    h.step();
    let _ = h.get_by_label("this sheet");
}

/// A few frames: a menu opens the frame after its click, and its item acts the frame after.
fn steps(h: &mut Harness<'static, GlintApp>, n: usize) {
    for _ in 0..n {
        h.step();
    }
}

#[test]
fn a_gltf_model_opens_as_a_scene_and_save_does_not_overwrite_it() {
    let dir = temp_dir("gltf");
    let model = dir.join("triangle.glb");
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/hostile/gltf/valid_triangle.glb");
    std::fs::copy(&src, &model).expect("copy model");
    let before = std::fs::read(&model).expect("read");
    let mut h = harness(&model);
    step_until(&mut h, "the model to render", converged);
    let app = h.state();
    assert!(app.title().contains("triangle.glb"), "{}", app.title());
    assert_eq!(app.doc.desc().objects.len(), 2, "the model and its ground");
    assert!(app.render.scene.as_ref().expect("scene").triangle_count() == 1);
    h.state_mut().save();
    assert!(asks_where_to_save(h.state()), "Save asks where the scene file goes");
    assert_eq!(std::fs::read(&model).expect("read"), before, "the model is untouched");
}

#[test]
fn a_dropped_obj_model_opens_as_a_scene_and_save_does_not_overwrite_it() {
    let (mut h, dir) = open("dropped_obj");
    step_until(&mut h, "the first scene", converged);
    let model = dir.join("model.obj");
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/teapot.obj"), &model).expect("copy model");
    let before = std::fs::read(&model).expect("read");
    h.input_mut().dropped_files.push(Arc::new(Dropped(model.clone())));
    step_until(&mut h, "the model's scene", |a| {
        a.title().contains("model.obj") && converged(a)
    });
    let app = h.state();
    assert_eq!(app.doc.desc().objects.len(), 2, "the model and its ground");
    let teapot = glint::scene::obj::load_obj_file(&model).expect("teapot");
    assert_eq!(
        app.render.scene.as_ref().expect("scene").triangle_count(),
        teapot.triangles.len()
    );
    // Framed: the camera looks at the centre of the model's box.
    let (lo, hi) = teapot
        .positions
        .iter()
        .fold((glam::Vec3::INFINITY, glam::Vec3::NEG_INFINITY), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    let centre = ((lo + hi) * 0.5).as_dvec3();
    assert!((glam::DVec3::from(app.doc.desc().camera.look_at) - centre).length() < 1e-6);
    h.state_mut().save();
    assert!(asks_where_to_save(h.state()), "Save asks where the scene file goes");
    assert_eq!(std::fs::read(&model).expect("read"), before, "the model is untouched");
}

#[test]
fn the_render_follows_the_viewport_size_and_the_pixel_size() {
    use glint::viewer::PixelSize;
    let dir = temp_dir("viewport");
    let scene = write_scene(&dir);
    let mut h = harness_with(&scene, PixelSize::X4);
    let fitted = |a: &GlintApp| {
        converged(a)
            && a.viewport_fit
                .is_some_and(|f| (f.width, f.height) == (a.render.image.width, a.render.image.height))
    };
    step_until(&mut h, "the viewport-sized render", fitted);
    // The kittest screen is 1 point per pixel: at 4x the image is a quarter of the viewport.
    let (avail, w4, h4) = {
        let a = h.state();
        let avail = a.viewport_avail().expect("a viewport");
        (avail, a.render.image.width, a.render.image.height)
    };
    assert_eq!((w4, h4), ((avail.width() / 4.0) as u32, (avail.height() / 4.0) as u32));
    let built = h.state().render.scene.as_ref().expect("scene").settings.clone();
    assert_eq!(
        (built.width, built.height),
        (w4, h4),
        "the tracer renders the viewport's size"
    );
    // The document keeps the scene's own size (Render Final and Save use it).
    assert_eq!(
        (h.state().doc.desc().render.width, h.state().doc.desc().render.height),
        (64, 48)
    );
    assert!(!h.state().doc.is_dirty(), "fitting the viewport is not an edit");

    // A smaller window re-renders at the new size at once.
    h.set_size(egui::vec2(1000.0, 700.0));
    step_until(&mut h, "the resized render", |a| fitted(a) && a.render.image.width < w4);
    let (avail2, w, hgt) = {
        let a = h.state();
        (
            a.viewport_avail().expect("viewport"),
            a.render.image.width,
            a.render.image.height,
        )
    };
    assert!(avail2.width() < avail.width() && avail2.height() < avail.height());
    assert_eq!(
        (w, hgt),
        ((avail2.width() / 4.0) as u32, (avail2.height() / 4.0) as u32)
    );

    // 2x: twice as fine on each axis; the scene's resolution: the [render] size again.
    h.state_mut().pixel_size = PixelSize::X2;
    step_until(&mut h, "the 2x render", |a| fitted(a) && a.render.image.width > w);
    let now = h.state().viewport_avail().expect("viewport");
    assert_eq!(h.state().render.image.width, (now.width() / 2.0) as u32);
    h.state_mut().pixel_size = PixelSize::Scene;
    step_until(&mut h, "the scene-resolution render", |a| {
        converged(a) && a.viewport_fit.is_none() && (a.render.image.width, a.render.image.height) == (64, 48)
    });

    // The final render's frame fits: in this narrower-than-4:3 viewport the view widens its
    // vertical field of view so the 4:3 frame's width fits; in a wide window the field of view
    // is the scene's own.
    h.state_mut().pixel_size = PixelSize::X4;
    step_until(&mut h, "the 4x render again", fitted);
    let a = h.state();
    let fit = a.viewport_fit.expect("fit");
    let half = |deg: f32| (f64::from(deg).to_radians() * 0.5).tan();
    let aspect = fit.width as f64 / fit.height as f64;
    assert!(aspect < 4.0 / 3.0, "{aspect}");
    let widened = half(a.doc.desc().camera.vfov_deg) * (4.0 / 3.0) / aspect;
    assert!(
        (half(fit.vfov_deg) - widened).abs() < 1e-5,
        "{} vs {widened}",
        half(fit.vfov_deg)
    );
    h.set_size(egui::vec2(1800.0, 700.0));
    step_until(&mut h, "the wide render", |a| {
        fitted(a) && a.render.image.width > fit.width
    });
    let a = h.state();
    let wide = a.viewport_fit.expect("fit");
    assert!(wide.width as f64 / wide.height as f64 > 4.0 / 3.0);
    assert_eq!(wide.vfov_deg, a.doc.desc().camera.vfov_deg);
}

#[test]
fn hiding_deleting_and_duplicating_objects_from_the_outliner_and_the_keyboard() {
    let (mut h, dir) = open("outliner");
    let triangles = |a: &GlintApp| a.render.scene.as_ref().map_or(0, |s| s.triangle_count());
    let with_teapot = triangles(h.state());
    assert!(with_teapot > 0);
    // Unchecking the teapot's box in the outliner hides it: no triangles are rendered.
    h.get_by_label("visible teapot").click();
    step_until(&mut h, "the render without the teapot", |a| {
        converged(a) && triangles(a) == 0
    });
    assert_eq!(h.state().doc.desc().objects[1].visible, Some(false));
    // Saved, the key is written; loaded again, the teapot stays hidden.
    let saved = dir.join("hidden.toml");
    h.state_mut().save_as(saved.clone());
    let text = std::fs::read_to_string(&saved).expect("saved");
    assert!(text.contains("visible = false"), "{text}");
    // H on the selected teapot shows it again.
    h.get_by_label("teapot").click();
    steps(&mut h, 2);
    h.key_press(egui::Key::H);
    step_until(&mut h, "the teapot again", |a| {
        converged(a) && triangles(a) == with_teapot
    });
    assert_eq!(
        h.state().doc.desc().objects[1].visible,
        None,
        "shown is the default, no key"
    );
    // Ctrl+D duplicates it (twice the triangles), Delete removes the copy, undo brings it back.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::D);
    step_until(&mut h, "two teapots", |a| {
        converged(a) && triangles(a) == 2 * with_teapot
    });
    assert_eq!(h.state().doc.desc().objects.len(), 3);
    assert_eq!(h.state().doc.desc().objects[2].name.as_deref(), Some("teapot copy"));
    steps(&mut h, 2);
    h.key_press(egui::Key::Delete);
    step_until(&mut h, "one teapot", |a| {
        converged(a) && a.doc.desc().objects.len() == 2
    });
    assert_eq!(triangles(h.state()), with_teapot);
    steps(&mut h, 2);
    h.state_mut().undo();
    step_until(&mut h, "the copy back", |a| {
        converged(a) && triangles(a) == 2 * with_teapot
    });
    // Escape selects nothing.
    h.key_press(egui::Key::Escape);
    steps(&mut h, 2);
    assert_eq!(h.state().doc.selection, glint::viewer::Selection::None);
}

#[test]
fn a_selected_object_is_outlined_along_its_silhouette_and_can_be_framed() {
    let (mut h, _dir) = open("outline");
    h.get_by_label("ball").click();
    let outlined = |a: &GlintApp| a.render.scene.as_ref().is_some_and(|s| a.outline.ids(s).is_some());
    step_until(&mut h, "the object ids", outlined);
    h.step();
    let app = h.state();
    let scene = app.render.scene.clone().expect("scene");
    let (ids, width) = app.outline.ids(&scene).expect("ids");
    // The ids are the picking rays': the same as casting them again.
    assert_eq!(ids, glint::viewer::object_ids(&scene).as_slice());
    let mask = glint::viewer::outline_mask(ids, width, 0);
    let drawn: Vec<usize> = (0..mask.len()).filter(|&i| mask[i]).collect();
    assert!(drawn.len() > 20, "{} outline pixels", drawn.len());
    // Each lies on the ball, at its edge; and the image agrees: most of them are red (the
    // rest blend with the background, or lie on the ball's unlit side).
    assert!(drawn.iter().all(|&i| ids[i] == 0));
    let red = drawn
        .iter()
        .filter(|&&i| app.render.image.linear[i].x > 1.5 * app.render.image.linear[i].y)
        .count();
    assert!(2 * red > drawn.len(), "{red} of {} outline pixels are red", drawn.len());
    let inside = ids.iter().filter(|&&id| id == 0).count();
    assert!(drawn.len() < inside, "an outline, not the whole ball");
    // View > Frame Selected aims at the ball's centre.
    h.state_mut().frame_selected();
    let look = h.state().doc.desc().camera.look_at;
    assert!(
        (glam::DVec3::from(look) - glam::DVec3::new(-0.9, 0.5, 0.0)).length() < 1e-4,
        "{look:?}"
    );
}

#[test]
fn dragging_the_gizmos_x_arrow_moves_the_object_along_x_as_the_projection_says() {
    let (mut h, _dir) = open("gizmo");
    h.get_by_label("ball").click();
    step_until(&mut h, "the selection", |a| converged(a) && a.gizmo_target().is_some());
    let app = h.state();
    let scene = app.render.scene.clone().expect("scene");
    let cam = scene.camera;
    let (_, centre) = app.gizmo_target().expect("a gizmo");
    let arrows = glint::viewer::arrows(&cam, centre);
    let x = arrows.iter().find(|a| a.axis == 0).expect("the x arrow");
    let rect = app.image_rect().expect("image drawn");
    let scale = rect.width() / app.render.image.width as f32;
    let before = app.doc.desc().objects[0].clone();
    // From the arrow's middle, 100 screen pixels along its direction on screen.
    let (dx, dy) = (x.to.0 - x.from.0, x.to.1 - x.from.1);
    let len = (dx * dx + dy * dy).sqrt();
    let dir = egui::vec2(dx / len, dy / len);
    let start = rect.min + egui::vec2((x.from.0 + x.to.0) * 0.5, (x.from.1 + x.to.1) * 0.5) * scale;
    let end = start + dir * 100.0;
    let button = |pos, pressed| egui::Event::PointerButton {
        pos,
        button: egui::PointerButton::Primary,
        pressed,
        modifiers: egui::Modifiers::NONE,
    };
    h.input_mut().events.push(egui::Event::PointerMoved(start));
    h.step();
    h.input_mut().events.push(button(start, true));
    h.step();
    for k in 1..=10 {
        h.input_mut()
            .events
            .push(egui::Event::PointerMoved(start + dir * (10.0 * k as f32)));
        h.step();
    }
    // Where the image was drawn in the frame that applied the last move (a side panel can
    // widen by a few points as its numbers grow, moving the viewport under the mouse; the
    // object follows the mouse in the image as drawn).
    let last_rect = h.state().image_rect().expect("image drawn");
    h.input_mut().events.push(button(end, false));
    h.step();
    assert!(h.state().gizmo_drag.is_none());
    // The expected move, from the camera's projection alone: where along x the centre must
    // go for its axis to pass under each mouse position (found by bisection on `project`).
    let film_in = |r: egui::Rect, p: egui::Pos2| {
        let sc = r.width() / cam.width as f32;
        ((p.x - r.min.x) / sc, (p.y - r.min.y) / sc)
    };
    let along = |p: (f32, f32)| {
        let (mut lo, mut hi) = (-5.0f32, 5.0f32);
        let screen_x = |s: f32| cam.project(centre + glam::Vec3::X * s).expect("in view");
        // The projected axis is a line; bisect on the coordinate along its screen direction.
        let key = |q: (f32, f32)| q.0 * dir.x + q.1 * dir.y;
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if key(screen_x(mid)) < key(p) {
                lo = mid
            } else {
                hi = mid
            }
        }
        0.5 * (lo + hi)
    };
    let expected = along(film_in(last_rect, end)) - along(film_in(rect, start));
    // The ball has no other transform: its centre (the field the inspector shows) moves.
    let after = h.state().doc.desc().objects[0].clone();
    assert_eq!(after.translate, None);
    let moved = glam::DVec3::from(after.center.expect("centre")) - glam::DVec3::from(before.center.expect("centre"));
    assert!(moved.y == 0.0 && moved.z == 0.0, "only x moves: {moved}");
    assert!(
        (moved.x - f64::from(expected)).abs() < 2e-3,
        "moved {} vs the projection's {expected}",
        moved.x
    );
    assert!(moved.x > 0.2, "a 100 px drag is a visible move: {}", moved.x);
    // One undo step takes the whole drag back.
    step_until(&mut h, "the moved render", converged);
    h.state_mut().undo();
    assert_eq!(h.state().doc.desc().objects[0], before);
}

#[test]
fn open_recent_lists_opened_and_saved_files_and_panels_can_be_hidden() {
    let dir = temp_dir("recent");
    let scene = write_scene(&dir);
    let state = dir.join("state");
    let make = || {
        let ctx = egui::Context::default();
        let options = AppOptions {
            recovery_dir: Some(state.clone()),
            pixel_size: glint::viewer::PixelSize::Scene,
            ..Default::default()
        };
        let app = GlintApp::new(&ctx, Some(scene.clone()), options);
        Harness::builder()
            .with_size(egui::vec2(1280.0, 900.0))
            .build_ui_state(|ui, app: &mut GlintApp| app.frame_ui(ui), app)
    };
    let abs = |p: &Path| std::path::absolute(p).expect("absolute");
    let mut h = make();
    step_until(&mut h, "the scene", converged);
    assert_eq!(h.state().doc.recent, vec![abs(&scene)]);
    let copy = dir.join("copy.toml");
    h.state_mut().save_as(copy.clone());
    assert_eq!(h.state().doc.recent, vec![abs(&copy), abs(&scene)]);
    drop(h);
    // A new viewer reads the list (and puts the scene it opens first again).
    let mut h = make();
    step_until(&mut h, "the scene again", converged);
    assert_eq!(h.state().doc.recent, vec![abs(&scene), abs(&copy)]);
    // File > Open Recent > copy.toml opens it.
    h.get_by_label("File").click();
    steps(&mut h, 3);
    h.get_by_label("Open Recent").hover();
    steps(&mut h, 3);
    h.get_by_label("copy.toml").click();
    step_until(&mut h, "the copy", |a| a.title().contains("copy.toml") && converged(a));
    // View > Panels: the tools panel hides and shows.
    assert!(h.query_by_label("Compare").is_some());
    h.state_mut().show_tools = false;
    steps(&mut h, 2);
    assert!(h.query_by_label("Compare").is_none());
    h.state_mut().show_tools = true;
    steps(&mut h, 2);
    assert!(h.query_by_label("Compare").is_some());
}

/// Glint's own file picker (used where no native dialog can open): Ctrl+O lists the scene's
/// folder, a folder entry opens it, a file entry fills the name, Open opens the model; Up goes
/// back to the parent, Cancel closes with nothing chosen, and the main window has no path
/// field to type into.
#[test]
fn the_in_app_file_picker_walks_folders_and_opens_a_model() {
    let (mut h, dir) = open("picker");
    assert!(
        h.query_by_label("file name").is_none(),
        "no path field in the main window"
    );
    let models = dir.join("models");
    std::fs::create_dir_all(&models).expect("folder");
    std::fs::write(models.join("box.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").expect("obj");
    std::fs::write(models.join("notes.txt"), "not a model").expect("txt");
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::O);
    h.step();
    h.step();
    let picker_dir = |h: &Harness<'static, GlintApp>| {
        h.state()
            .dialogs
            .picker
            .as_ref()
            .expect("the picker is open")
            .dir()
            .to_path_buf()
    };
    assert_eq!(picker_dir(&h), std::path::absolute(&dir).expect("absolute"));
    assert!(h.query_by_label("scene.toml").is_some(), "the scene's folder is listed");
    h.get_by_label("models/").click();
    h.step();
    h.step();
    assert!(picker_dir(&h).ends_with("models"));
    assert!(
        h.query_by_label("notes.txt").is_none(),
        "only scenes and models are offered"
    );
    h.get_by_label("Up").click();
    h.step();
    h.step();
    assert!(!picker_dir(&h).ends_with("models"), "{}", picker_dir(&h).display());
    h.get_by_label("Cancel").click();
    h.step();
    h.step();
    assert!(h.state().dialogs.picker.is_none());
    assert!(h.state().messages.iter().any(|m| m == "no file chosen"));
    // Again, through the menu: into the folder, the file picked from the list.
    h.get_by_label("File").click();
    for _ in 0..3 {
        h.step();
    }
    // The menu's item (as wide as the menu), not the toolbar's button of the same name that
    // the open menu covers; clicked through accesskit, which needs no free spot on screen.
    let items: Vec<_> = h.query_all_by_label_contains("Open…").collect();
    assert_eq!(items.len(), 2, "the toolbar's button and the menu's item");
    let menu_item = items
        .iter()
        .max_by(|a, b| a.rect().width().total_cmp(&b.rect().width()))
        .expect("File > Open…");
    menu_item.click_accesskit();
    for _ in 0..3 {
        h.step();
    }
    h.get_by_label("models/").click();
    h.step();
    h.step();
    h.get_by_label("box.obj").click();
    h.step();
    h.get_by_label("Open file").click();
    step_until(&mut h, "the model to open", |a| {
        a.doc.scene_path.as_ref().is_some_and(|p| p.ends_with("box.obj")) && converged(a)
    });
    assert!(h.state().error.is_none(), "{:?}", h.state().error);
}

/// The camera, the gizmo's centre and the projection of the built scene's points to the film.
fn gizmo_view(
    app: &GlintApp,
) -> (
    glint::scene::Camera,
    glam::Vec3,
    impl Fn(glam::Vec3) -> (f32, f32) + use<>,
) {
    let (_, centre) = app.gizmo_target().expect("a gizmo");
    let cam = app.render.scene.as_ref().expect("scene").camera;
    (cam, centre, move |p: glam::Vec3| cam.project(p).expect("in view"))
}

/// Presses the primary button at film position `from`, moves to `to` in ten steps and
/// releases there. Each position goes to the screen through the image as last drawn: a side
/// panel whose numbers grow as the drag edits them can move the viewport a few points, and a
/// hand follows the image, not the screen.
fn drag(h: &mut Harness<'static, GlintApp>, from: (f32, f32), to: (f32, f32)) {
    let button = |pos, pressed| egui::Event::PointerButton {
        pos,
        button: egui::PointerButton::Primary,
        pressed,
        modifiers: egui::Modifiers::NONE,
    };
    let p = aim(h, from);
    h.input_mut().events.push(button(p, true));
    h.step();
    for k in 1..10 {
        let t = k as f32 / 10.0;
        let p = film_to_screen(h, (from.0 + (to.0 - from.0) * t, from.1 + (to.1 - from.1) * t));
        h.input_mut().events.push(egui::Event::PointerMoved(p));
        h.step();
    }
    let p = aim(h, to);
    h.input_mut().events.push(button(p, false));
    h.step();
}

/// Where film position `p` is on the screen in the image as last drawn.
fn film_to_screen(h: &Harness<'static, GlintApp>, (x, y): (f32, f32)) -> egui::Pos2 {
    let app = h.state();
    let rect = app.image_rect().expect("drawn");
    rect.min + egui::vec2(x, y) * (rect.width() / app.render.image.width as f32)
}

/// Moves the pointer to film position `p` and, while the frame that took the move laid the
/// image out elsewhere (a panel's numbers or status changed its width), aims again, as a hand
/// would: a press or release there then lands on `p`. Returns the screen position.
fn aim(h: &mut Harness<'static, GlintApp>, p: (f32, f32)) -> egui::Pos2 {
    for _ in 0..8 {
        let before = h.state().image_rect();
        let at = film_to_screen(h, p);
        h.input_mut().events.push(egui::Event::PointerMoved(at));
        h.step();
        if h.state().image_rect() == before {
            break;
        }
    }
    film_to_screen(h, p)
}

/// E picks the rotate gizmo: dragging along the y ring from one of its points to the point
/// 40 degrees on turns the teapot 40 degrees about y; undo takes it back. R picks scale:
/// dragging the x box from the arrow's tip to 1.5 arrow lengths out makes the teapot 1.5
/// times wider along x only. Where to drag comes from the camera's projection alone.
#[test]
fn rotate_and_scale_gizmos_turn_and_stretch_the_teapot_by_what_the_projection_says() {
    let (mut h, _dir) = open("rotate_scale");
    h.get_by_label("teapot").click();
    step_until(&mut h, "the selection", |a| converged(a) && a.gizmo_target().is_some());
    h.key_press(egui::Key::E);
    h.step();
    assert_eq!(h.state().gizmo_mode, glint::viewer::GizmoMode::Rotate);
    let (cam, centre, screen) = gizmo_view(h.state());
    let len = glint::viewer::gizmo_length(&cam, centre).expect("in front") as f32;
    // The y ring's point at angle t: centre + (z cos t + x sin t) len; a right-handed turn
    // about y carries it to t + the angle.
    let on_y_ring = |deg: f32| {
        let t = deg.to_radians();
        screen(centre + (glam::Vec3::Z * t.cos() + glam::Vec3::X * t.sin()) * len)
    };
    drag(&mut h, on_y_ring(-20.0), on_y_ring(20.0));
    let r = h.state().doc.desc().objects[1].rotate_deg.expect("rotated");
    assert!(
        (glam::Vec3::from(r) - glam::Vec3::new(0.0, 40.0, 0.0)).length() < 0.5,
        "{r:?}"
    );
    step_until(&mut h, "the turned teapot", converged);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.step();
    assert_eq!(
        h.state().doc.desc().objects[1].rotate_deg,
        None,
        "one undo takes the turn back"
    );
    step_until(&mut h, "the undone turn", converged);
    h.key_press(egui::Key::R);
    h.step();
    let tip = screen(centre + glam::Vec3::X * len);
    let out = screen(centre + glam::Vec3::X * 1.5 * len);
    drag(&mut h, tip, out);
    let s = h.state().doc.desc().objects[1].scale.expect("scaled").as_vec();
    assert!((s[0] - 0.6).abs() < 0.01 && s[1] == 0.4 && s[2] == 0.4, "{s:?}");

    // A directional light's handle arrives at the camera's pivot along the light; dragging
    // its tail to where the tail of another direction would be aims the light that way.
    h.get_by_label("Add directional light").click();
    step_until(&mut h, "the new light", |a| {
        converged(a)
            && matches!(
                a.gizmo_target(),
                Some((glint::viewer::GizmoTarget::LightDirection(_), _))
            )
    });
    let (cam, pivot, screen) = gizmo_view(h.state());
    let handle = 1.5 * glint::viewer::gizmo_length(&cam, pivot).expect("in front") as f32;
    let old = glam::Vec3::from(h.state().doc.desc().lights[1].direction.expect("a direction")).normalize();
    // Light travelling away from the camera and to the left, down: its tail faces the camera.
    let new = glam::Vec3::new(-0.35, -0.45, -0.82).normalize();
    drag(&mut h, screen(pivot - old * handle), screen(pivot - new * handle));
    let aimed = glam::Vec3::from(h.state().doc.desc().lights[1].direction.expect("a direction"));
    assert!((aimed.normalize() - new).length() < 0.02, "{aimed} vs {new}");
}

/// Ctrl+A selects every object (both outlined, the inspector says how many); the group's
/// gizmo moves them together by the same amount; Shift + click in the outliner takes one out
/// and puts it back; Delete removes both in one undo step.
#[test]
fn select_all_moves_and_deletes_the_objects_together() {
    let (mut h, _dir) = open("select_all");
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    step_until(&mut h, "the selection", |a| converged(a) && a.gizmo_target().is_some());
    assert_eq!(h.state().doc.selected_objects(), vec![0, 1]);
    assert!(h.query_by_label_contains("2 objects selected").is_some());
    assert!(matches!(
        h.state().gizmo_target(),
        Some((glint::viewer::GizmoTarget::Group, _))
    ));
    let (cam, centre, screen) = gizmo_view(h.state());
    // The x arrow's middle, and its direction on screen.
    let len = glint::viewer::gizmo_length(&cam, centre).expect("in front") as f32;
    let mid = screen(centre + glam::Vec3::X * 0.5 * len);
    let (tip, base) = (screen(centre + glam::Vec3::X * len), screen(centre));
    let n = ((tip.0 - base.0).powi(2) + (tip.1 - base.1).powi(2)).sqrt();
    let along = |d: f32| (mid.0 + (tip.0 - base.0) / n * d, mid.1 + (tip.1 - base.1) / n * d);
    let (ball0, pot0) = {
        let d = &h.state().doc.desc();
        (
            d.objects[0].center.expect("centre")[0],
            d.objects[1].translate.expect("translate")[0],
        )
    };
    drag(&mut h, mid, along(30.0));
    let d = &h.state().doc.desc();
    let (db, dp) = (
        d.objects[0].center.expect("centre")[0] - ball0,
        d.objects[1].translate.expect("t")[0] - pot0,
    );
    assert!(db > 0.05 && (db - dp).abs() < 1e-9, "ball moved {db}, teapot {dp}");
    assert_eq!(d.objects[0].center.expect("c")[1], 0.5, "along x only");
    // Shift + click in the outliner: the teapot leaves the selection, then comes back.
    h.get_by_label("teapot").click_modifiers(egui::Modifiers::SHIFT);
    h.step();
    assert_eq!(h.state().doc.selected_objects(), vec![0]);
    h.get_by_label("teapot").click_modifiers(egui::Modifiers::SHIFT);
    h.step();
    assert_eq!(h.state().doc.selected_objects().len(), 2);
    h.key_press(egui::Key::Delete);
    h.step();
    assert!(h.state().doc.desc().objects.is_empty(), "both deleted");
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.step();
    assert_eq!(h.state().doc.desc().objects.len(), 2, "one undo brings both back");
}

/// File > New (Ctrl+N) starts an empty scene (sky, key light, ground) with no file: Save asks
/// where it goes, through the picker, and writes a scene that opens again as it was. With
/// unsaved edits it asks first.
#[test]
fn a_new_scene_has_no_file_until_saved_where_the_picker_says() {
    let (mut h, dir) = open("new");
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::N);
    step_until(&mut h, "the new scene", |a| {
        a.doc.desc().objects.len() == 1 && converged(a)
    });
    let app = h.state();
    assert_eq!(app.doc.scene_path, None);
    assert_eq!(app.doc.desc().objects[0].name.as_deref(), Some("ground"));
    assert!(app.doc.desc().environment.is_some() && !app.doc.desc().lights.is_empty());
    // An edit, then New again: the unsaved-changes question comes first.
    h.get_by_label("Add sphere").click();
    h.step();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::N);
    h.step();
    h.step();
    assert!(h.query_by_label_contains("start a new scene").is_some(), "asks first");
    h.get_by_label("Cancel").click();
    h.step();
    assert_eq!(h.state().doc.desc().objects.len(), 2, "the edit stays");
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    let out = dir.join("new.toml");
    pick(&mut h, &out);
    step_until(&mut h, "the save", |a| !a.doc.is_dirty());
    let (saved, _) = glint::scene::SceneSource::read(&out).expect("the saved scene opens");
    assert_eq!(saved.objects.len(), 2, "the ground and the added sphere");
    assert_eq!(h.state().doc.scene_path.as_deref(), Some(out.as_path()));
}
