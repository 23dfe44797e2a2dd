//! The material inspector's texture controls: the `albedo_texture` (chosen in a file dialog,
//! or an image dropped on the window while the material is selected), its wrap mode, scale and
//! offset.

use crate::scene_desc::{MaterialDesc, TextureWrap};
use egui::{DragValue, Ui};

/// File extensions the viewer treats as textures when dropped or picked.
pub const TEXTURE_EXTENSIONS: [&str; 4] = ["png", "jpg", "jpeg", "exr"];

/// Whether `path` looks like a texture image (by extension).
pub fn is_texture_file(path: &std::path::Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| TEXTURE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

/// Draws the texture controls of material `m`; returns true when "Choose…" was clicked.
pub fn albedo_texture_ui(ui: &mut Ui, m: &mut MaterialDesc) -> bool {
    let mut choose = false;
    ui.horizontal(|ui| {
        ui.label("albedo texture");
        let shown = m.albedo_texture.as_deref().map_or_else(
            || "none".to_string(),
            |t| {
                std::path::Path::new(t)
                    .file_name()
                    .map_or_else(|| t.to_string(), |n| n.to_string_lossy().into_owned())
            },
        );
        let r = ui.monospace(shown);
        if let Some(t) = &m.albedo_texture {
            r.on_hover_text(t.as_str());
        }
        choose = ui
            .button("Choose texture…")
            .on_hover_text("PNG, JPEG or EXR; or drop an image on the window")
            .clicked();
        if m.albedo_texture.is_some() && ui.button("Remove").on_hover_text("Remove the texture").clicked() {
            m.albedo_texture = None;
        }
    });
    if m.albedo_texture.is_some() {
        ui.horizontal(|ui| {
            ui.label("wrap");
            let mut wrap = m.texture_wrap.unwrap_or_default();
            ui.radio_value(&mut wrap, TextureWrap::Repeat, "repeat");
            ui.radio_value(&mut wrap, TextureWrap::Clamp, "clamp");
            ui.radio_value(&mut wrap, TextureWrap::Mirror, "mirror");
            // Saved only when it differs from the default, to keep files as written.
            if wrap != m.texture_wrap.unwrap_or_default() {
                m.texture_wrap = Some(wrap);
            }
        });
        pair_ui(ui, "texture scale", &mut m.texture_scale, [1.0, 1.0]);
        pair_ui(ui, "texture offset", &mut m.texture_offset, [0.0, 0.0]);
    }
    choose
}

fn pair_ui(ui: &mut Ui, label: &str, value: &mut Option<[f32; 2]>, default: [f32; 2]) {
    ui.horizontal(|ui| {
        let l = ui.label(label);
        let mut v = value.unwrap_or(default);
        let mut changed = false;
        for c in &mut v {
            changed |= ui
                .add(DragValue::new(c).speed(0.01).range(-1e6..=1e6))
                .labelled_by(l.id)
                .changed();
        }
        if changed {
            *value = Some(v);
        }
    });
}
