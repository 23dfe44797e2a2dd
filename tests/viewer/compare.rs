//! The viewer's A/B tools and statistics panel, driven with egui_kittest by their labels:
//! Snapshot A and the split are display only (no new render, A unchanged while the live image
//! changes; dragging the divider moves it, not the camera), a reference of the image on screen
//! measures RMSE 0 (EXR) or within the 8-bit tolerance (PNG), a reference of another size is
//! a message, and the statistics show nonzero rays per second after a pass.

use crate::support::viewer_harness::{converged, harness, pick, step_until, temp_dir};

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use glint::compare::EIGHT_BIT_TOLERANCE;
use glint::viewer::{CompareMode, GlintApp, Side};
use std::path::PathBuf;
use std::time::Duration;

fn open(name: &str, extra_render: &str) -> (Harness<'static, GlintApp>, PathBuf) {
    let dir = temp_dir("compare", name);
    let scene = crate::support::viewer_harness::write_ball_and_teapot(&dir, extra_render);
    let mut h = harness(&scene);
    step_until(&mut h, "the scene to render", converged);
    (h, dir)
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
    let smooth = h.state().render.image.linear.clone();
    h.get_by_label("Snapshot A").click();
    steps(&mut h, 2);
    let g = h.state().render.generation;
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
    assert_eq!(app.render.generation, g, "the split restarted a render");
    assert_eq!(app.compare.side_at(10.0, 64.0), Side::A);
    assert_eq!(app.compare.side_at(20.0, 64.0), Side::Live);
    // Dragging the divider moves it, not the camera.
    let camera = app.doc.desc().camera.clone();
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
    assert_eq!(app.doc.desc().camera, camera, "dragging the divider orbited the camera");
    assert_eq!(app.render.generation, g, "dragging the divider restarted a render");
    // A flat render changes the live image; A is the smooth one still.
    h.get_by_label("all flat").click();
    let g = h.state().render.generation;
    step_until(&mut h, "the flat render", |a| a.render.generation > g && converged(a));
    let app = h.state();
    assert_eq!(app.compare.snapshot.as_ref().expect("A").pixels, smooth, "A changed");
    let changed = smooth
        .iter()
        .zip(&app.render.image.linear)
        .filter(|(a, b)| a != b)
        .count();
    assert!(changed > 20, "only {changed} pixels differ between A and live");
    assert_eq!(app.compare.mode, CompareMode::Split);
    let m = settled_metrics(&mut h);
    assert!(m.rmse > 0.0, "{m:?}");
    assert!(h.query_by_label_contains("RMSE vs A").is_some());
    // After a resolution change A no longer fits: a message, not a panic or a stretched A.
    h.get_by_label("width").set_value_accesskit(80.0);
    let g = h.state().render.generation;
    step_until(&mut h, "the wider render", |a| a.render.generation > g && converged(a));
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
        (
            a.render.image.width,
            a.render.image.height,
            a.render.image.exposure_ev(),
        )
    };
    let linear = h.state().render.image.linear.clone();
    let exr = dir.join("ref.exr");
    let png = dir.join("ref.png");
    glint::image_io::save_image(&exr, &linear, w, ht, ev).expect("exr");
    glint::image_io::save_image(&png, &linear, w, ht, ev).expect("png");
    for (path, tolerance) in [(&exr, 0.0), (&png, EIGHT_BIT_TOLERANCE)] {
        h.get_by_label("Choose reference…").click();
        pick(&mut h, path);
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
    h.get_by_label("Choose reference…").click();
    pick(&mut h, &small);
    steps(&mut h, 4);
    let problem = h.state().compare_problem().expect("a size message");
    assert!(problem.contains("32x24") && problem.contains("64x48"), "{problem}");
    assert!(h.query_by_label_contains("32x24, the image 64x48").is_some());
    // A missing file is refused in the picker, which stays open until cancelled; a file that
    // is not an image is an error in the panel. Either way the loaded reference stays.
    let missing = dir.join("missing.exr");
    h.get_by_label("Choose reference…").click();
    h.step();
    h.get_by_label("file name")
        .set_text_value_accesskit(&missing.display().to_string());
    h.step();
    h.get_by_label("Open file").click();
    steps(&mut h, 2);
    assert!(h.state().dialogs.picker.is_some(), "the picker stays open");
    assert!(h.query_by_label_contains("no file").is_some());
    h.get_by_label("Cancel").click();
    steps(&mut h, 2);
    assert!(h.state().dialogs.picker.is_none());
    let broken = dir.join("broken.png");
    std::fs::write(&broken, b"not a png").expect("write");
    h.get_by_label("Choose reference…").click();
    pick(&mut h, &broken);
    let shown = h.query_by_label_contains("cannot load the reference").is_some()
        || matches!(&h.state().compare.metrics, Some(Err(e)) if e.contains("broken.png"));
    assert!(shown, "the load error is shown: {:?}", h.state().compare.metrics);
    steps(&mut h, 2);
    let app = h.state();
    assert_eq!(app.compare.reference.as_ref().map(|(p, _)| p.clone()), Some(small));
}

#[test]
fn statistics_show_rays_per_second_after_a_pass() {
    let (mut h, _dir) = open("stats", "");
    steps(&mut h, 2);
    let app = h.state();
    let st = &app.render.render_stats;
    assert_eq!(st.generation, app.render.generation);
    assert!(st.first_image_s.is_some_and(|t| t > 0.0), "{st:?}");
    let passes = app.render.status.as_ref().expect("status").pass_count;
    assert_eq!(st.passes.len(), passes, "one entry per pass");
    let [(_, primary), (_, shadow), ..] = st.rays_per_s();
    assert!(primary > 0.0 && shadow > 0.0, "{:?}", st.rays_per_s());
    // 64x48 pixels at 2 spp, one primary ray per sample, plus the previews' anchors.
    assert!(st.counters.primary >= 64 * 48 * 2);
    let shown = glint::viewer::rate(primary);
    assert!(h.query_by_label(&shown).is_some(), "no label '{shown}'");
    let label = format!("BVH nodes ({}-wide)", glint::accel::bvh::WIDTH);
    assert!(h.query_by_label(&label).is_some());
    let nodes = app.render.scene.as_ref().expect("scene").geometry.bvh_node_count();
    assert!(nodes > 0 && h.query_by_label(&nodes.to_string()).is_some());
}

#[test]
fn statistics_count_pixels_adaptive_sampling_stopped() {
    let (mut h, _dir) = open("adaptive", "adaptive_threshold = 0.2\nadaptive_min_spp = 2\n");
    // Raise the target so adaptive sampling has passes in which to stop pixels.
    h.get_by_label("target spp").set_value_accesskit(16.0);
    let g = h.state().render.generation;
    step_until(&mut h, "the 16 spp render", |a| a.render.generation > g && converged(a));
    let s = h.state().render.status.clone().expect("status");
    let (stopped, total) = s.pixels_stopped.expect("counted with adaptive sampling");
    assert_eq!(total, 64 * 48);
    // The flat background converges at once: many pixels stop, the edges do not.
    assert!(stopped > total / 4 && stopped < total, "{stopped} of {total}");
    assert!(h.query_by_label_contains(&format!("({stopped} of {total})")).is_some());
    // The render panel's neighbourhood radius reaches the render: a pixel now stops only with
    // every pixel within 3 of it, so fewer stop.
    h.get_by_label("adaptive radius").set_value_accesskit(3.0);
    let g = h.state().render.generation;
    step_until(&mut h, "the radius-3 render", |a| {
        a.render.generation > g && converged(a)
    });
    assert_eq!(h.state().doc.desc().render.adaptive_radius, 3);
    let (wide, _) = h
        .state()
        .render
        .status
        .clone()
        .expect("status")
        .pixels_stopped
        .expect("counted");
    assert!(wide < stopped, "radius 3 stopped {wide}, radius 1 {stopped}");
}
