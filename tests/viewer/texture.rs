//! The viewer's texture controls: typing a texture path on the selected material and
//! pressing Enter re-renders the ball with the texture's colour; dropping an image on the
//! window while a material is selected does the same (and is refused with a message when no
//! material is selected).

use crate::support::viewer_harness::{Dropped, converged, harness, step_until, temp_dir};

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use glint::viewer::GlintApp;
use std::path::{Path, PathBuf};

const SCENE: &str = r#"
[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
vfov_deg = 30.0
[render]
width = 48
height = 36
spp = 1
[[materials]]
name = "red"
albedo = [0.8, 0.1, 0.1]
[[lights]]
kind = "directional"
direction = [0.0, 0.0, -1.0]
intensity = 3.0
[[objects]]
kind = "sphere"
name = "ball"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "red"
"#;

fn setup(name: &str) -> (Harness<'static, GlintApp>, PathBuf) {
    let dir = temp_dir("viewer-texture", name);
    std::fs::write(dir.join("scene.toml"), SCENE).expect("scene");
    // A uniform green texture: wherever it is looked up, the ball turns green.
    image::RgbImage::from_pixel(8, 4, image::Rgb([20, 200, 40]))
        .save(dir.join("green.png"))
        .expect("png");
    let mut h = harness(&dir.join("scene.toml"));
    step_until(&mut h, "the scene to render", converged);
    (h, dir)
}

/// The linear colour at the image centre (the ball's middle).
fn centre(app: &GlintApp) -> glam::Vec3 {
    let (w, h) = (app.render.image.width as usize, app.render.image.height as usize);
    app.render.image.linear[(h / 2) * w + w / 2]
}

fn textured(app: &GlintApp) -> bool {
    app.render
        .scene
        .as_ref()
        .is_some_and(|s| s.materials[0].albedo_map.is_some())
}

#[test]
fn choosing_a_texture_in_the_picker_textures_the_material() {
    let (mut h, dir) = setup("picked");
    assert!(centre(h.state()).x > 2.0 * centre(h.state()).y, "the ball starts red");
    h.get_by_label("red").click();
    h.step();
    h.get_by_label("Choose texture…").click();
    // The click opens the picker; a new window shows from its second frame.
    for _ in 0..3 {
        h.step();
    }
    // The picker lists the scene's folder: the image is there, the scene file is not (not an image).
    assert!(h.query_by_label("green.png").is_some());
    assert!(h.query_by_label("scene.toml").is_none());
    h.get_by_label("green.png").click();
    h.step();
    h.get_by_label("Open file").click();
    let old = h.state().render.generation;
    step_until(&mut h, "the textured render", |a| {
        a.render.generation > old && textured(a) && converged(a)
    });
    let app = h.state();
    let chosen = app.doc.desc().materials[0].albedo_texture.clone().expect("a texture");
    assert!(chosen.ends_with("green.png"), "{chosen}");
    let c = centre(app);
    assert!(c.y > 2.0 * c.x, "the ball is now green: {c}");
    // Wrap, scale and offset controls appear once there is a texture.
    assert!(h.query_by_label("clamp").is_some());
    assert!(h.query_all_by_label("texture scale").count() >= 1);
    assert!(h.query_all_by_label("texture offset").count() >= 1);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn dropping_an_image_on_a_selected_material_textures_it() {
    let (mut h, dir) = setup("dropped");
    // Nothing selected: the drop is refused with a message, the scene is unchanged.
    h.input_mut()
        .dropped_files
        .push(std::sync::Arc::new(Dropped(dir.join("green.png"))));
    h.step();
    assert_eq!(h.state().doc.desc().materials[0].albedo_texture, None);
    assert!(h.state().messages.iter().any(|m| m.contains("select a material")));
    h.get_by_label("red").click();
    h.step();
    h.input_mut()
        .dropped_files
        .push(std::sync::Arc::new(Dropped(dir.join("green.png"))));
    let old = h.state().render.generation;
    step_until(&mut h, "the textured render", |a| {
        a.render.generation > old && textured(a) && converged(a)
    });
    let want = std::path::absolute(dir.join("green.png")).expect("absolute");
    assert_eq!(
        h.state().doc.desc().materials[0]
            .albedo_texture
            .as_deref()
            .map(Path::new),
        Some(want.as_path())
    );
    let c = centre(h.state());
    assert!(c.y > 2.0 * c.x, "the ball is now green: {c}");
    let _ = std::fs::remove_dir_all(dir);
}
