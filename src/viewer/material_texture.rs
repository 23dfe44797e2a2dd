//! The material inspector's texture controls: the `albedo_texture` path (typed, picked with
//! the native dialog, or an image dropped on the window while the material is selected), its
//! wrap mode, scale and offset. A typed path is applied when the field loses focus or Enter
//! is pressed, so a half-typed name does not start a render (and a warning) per keystroke.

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

/// Draws the controls for material `index`; returns true when "Browse" was clicked.
pub fn albedo_texture_ui(ui: &mut Ui, index: usize, m: &mut MaterialDesc) -> bool {
    let mut browse = false;
    ui.horizontal(|ui| {
        let l = ui.label("albedo texture");
        let id = egui::Id::unique(("albedo-texture-edit", index));
        let current = m.albedo_texture.clone().unwrap_or_default();
        let mut text = ui
            .data_mut(|d| d.get_temp::<String>(id))
            .unwrap_or_else(|| current.clone());
        let r = ui
            .add(
                egui::TextEdit::singleline(&mut text)
                    .desired_width(150.0)
                    .hint_text("none (PNG, JPEG, EXR)"),
            )
            .labelled_by(l.id)
            .on_hover_text("Relative to the scene file; applied on Enter");
        if r.lost_focus() {
            let t = text.trim();
            m.albedo_texture = (!t.is_empty()).then(|| t.to_string());
            ui.data_mut(|d| d.remove::<String>(id));
        } else if r.has_focus() {
            ui.data_mut(|d| d.insert_temp(id, text));
        }
        browse = ui.button("Browse…").clicked();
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
            // Saved only when it differs from the default, to keep files as written.
            if wrap != m.texture_wrap.unwrap_or_default() {
                m.texture_wrap = Some(wrap);
            }
        });
        pair_ui(ui, "texture scale", &mut m.texture_scale, [1.0, 1.0]);
        pair_ui(ui, "texture offset", &mut m.texture_offset, [0.0, 0.0]);
    }
    browse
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
