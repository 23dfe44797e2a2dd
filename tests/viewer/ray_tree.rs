//! The viewer's ray-tree inspector through the UI (egui_kittest): inspect mode, a click on the
//! image shows the panel with the pixel's tree, the ray count the tracer's own inspector gives,
//! Alt+click inspects without the mode, and a plain click outside the mode still selects.

use crate::support::viewer_harness::{converged, harness, step_until, temp_dir};

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use glam::Vec3;
use glint::tracer::Skips;
use glint::tracer::inspect::{SceneNames, inspect_pixel};
use glint::viewer::{GlintApp, Selection};
use std::path::PathBuf;

/// A mirror ball beside a glass ball on a floor, one light: every ray kind in a small image.
const SCENE: &str = r#"
[camera]
position = [0.0, 1.2, 5.0]
look_at = [0.0, 0.6, 0.0]
vfov_deg = 40.0
[render]
width = 64
height = 48
spp = 1
max_depth = 3
[[materials]]
name = "mirror"
reflectivity = 0.8
[[materials]]
name = "glass"
transparency = 1.0
ior = 1.5
[[materials]]
name = "floor"
[[lights]]
name = "key"
kind = "point"
position = [2.0, 4.0, 4.0]
intensity = 30.0
[[objects]]
kind = "sphere"
name = "mirror ball"
center = [-0.9, 0.5, 0.0]
radius = 0.5
material = "mirror"
[[objects]]
kind = "sphere"
name = "glass ball"
center = [0.9, 0.5, 0.0]
radius = 0.5
material = "glass"
[[objects]]
kind = "sphere"
name = "floor"
center = [0.0, -100.0, 0.0]
radius = 100.0
material = "floor"
"#;

fn open(name: &str) -> (Harness<'static, GlintApp>, PathBuf) {
    let dir = temp_dir("viewer-ray-tree", name);
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, SCENE).expect("scene");
    let mut h = harness(&scene);
    step_until(&mut h, "the scene to render", |a| {
        converged(a) && a.viewport_rect().is_some()
    });
    (h, dir)
}

/// The screen point of world point `p`, and its pixel.
fn screen_of(app: &GlintApp, p: Vec3) -> (egui::Pos2, (u32, u32)) {
    let cam = app.render.scene.as_ref().expect("scene").camera;
    let (x, y) = cam.project(p).expect("in view");
    let rect = app.viewport_rect().expect("viewport drawn");
    let scale = rect.width() / app.render.image.width as f32;
    let (px, py) = (x.floor(), y.floor());
    (
        rect.min + egui::vec2(px + 0.5, py + 0.5) * scale,
        (px as u32, py as u32),
    )
}

fn click(h: &mut Harness<'static, GlintApp>, pos: egui::Pos2, modifiers: egui::Modifiers) {
    h.hover_at(pos);
    h.step();
    for pressed in [true, false] {
        h.event_modifiers(
            egui::Event::PointerButton {
                pos,
                button: egui::PointerButton::Primary,
                pressed,
                modifiers,
            },
            modifiers,
        );
        h.step();
    }
    h.step();
}

/// The ray count the library's inspector gives for `pixel` in the app's scene.
fn expected_rays(app: &GlintApp, pixel: (u32, u32)) -> u32 {
    let scene = app.render.scene.as_ref().expect("scene");
    let names = SceneNames::from_desc(app.doc.desc());
    inspect_pixel(scene, &names, pixel.0, pixel.1, 0, Skips::default())
        .expect("inside")
        .rays
        .total()
}

#[test]
fn inspect_mode_click_shows_the_pixels_ray_tree() {
    let (mut h, _dir) = open("mode");
    // The glass ball: primary, refraction through it, reflections and shadow rays.
    h.get_by_label("inspect mode").click();
    h.step();
    h.step();
    let (pos, pixel) = screen_of(h.state(), Vec3::new(0.9, 0.5, 0.5));
    assert!(h.state().ray_tree.inspect_mode);
    click(&mut h, pos, egui::Modifiers::NONE);
    let app = h.state();
    assert_eq!(app.ray_tree.pixel, Some(pixel));
    let tree = app.ray_tree.tree.as_ref().expect("a tree is shown");
    let want = expected_rays(app, pixel);
    assert!(want >= 4, "the glass pixel spawns several rays: {want}");
    assert_eq!(tree.rays.total(), want);
    assert!(tree.rays.refraction >= 1 && tree.rays.shadow >= 1);
    assert_eq!(tree.root.hit.as_ref().expect("hit").object_name, "glass ball");
    // At 1 spp the pixel shown is that one sample: the tree's total is what the viewer shows.
    let shown = app.render.image.linear[pixel.1 as usize * app.render.image.width as usize + pixel.0 as usize];
    assert_eq!(shown.to_array(), tree.radiance);
    // The panel: the summary line with the count and one header per ray kind.
    let summary = format!("pixel ({}, {}) sample 0: {want} rays", pixel.0, pixel.1);
    assert!(
        h.query_all_by_label_contains(&summary).next().is_some(),
        "panel shows '{summary}'"
    );
    assert!(
        h.query_all_by_label_contains("primary (depth 0) -> glass ball")
            .next()
            .is_some()
    );
    assert!(
        h.query_all_by_label_contains("refraction (depth 1) -> glass ball")
            .next()
            .is_some()
    );
    // Inspect mode does not select.
    assert_eq!(h.state().doc.selection, Selection::None);
}

#[test]
fn alt_click_inspects_and_a_plain_click_still_selects() {
    let (mut h, _dir) = open("alt");
    let (pos, pixel) = screen_of(h.state(), Vec3::new(-0.9, 0.5, 0.5));
    click(&mut h, pos, egui::Modifiers::ALT);
    let app = h.state();
    assert!(!app.ray_tree.inspect_mode);
    let tree = app.ray_tree.tree.as_ref().expect("Alt+click inspects");
    assert_eq!(tree.rays.total(), expected_rays(app, pixel));
    assert!(tree.rays.reflection >= 1, "the mirror ball reflects");
    assert!(
        h.query_all_by_label_contains("mirror reflection (depth 1)")
            .next()
            .is_some()
    );
    // The panel may have changed the viewport's size: find the ball again.
    let (pos, _) = screen_of(h.state(), Vec3::new(-0.9, 0.5, 0.5));
    click(&mut h, pos, egui::Modifiers::NONE);
    assert_eq!(
        h.state().doc.selection,
        Selection::Object(0),
        "a plain click selects the mirror ball"
    );
}
