//! The menu bar (File, Edit, View, Render, Help), the keyboard shortcuts it lists (all of the
//! viewer's, handled here), and the shortcut sheet. Every item and key queues the same
//! [`Command`] as its toolbar button, which the frame applies in one place.

use super::app::GlintApp;
use super::commands::Command;
use super::document::Edit;
use super::gizmo::Mode;
use crate::scene_desc::{Integrator, RenderDesc};
use crate::tracer::views::View;
use egui::{Context, Key, KeyboardShortcut, Modifiers, Ui};

const OPEN: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::O);
const SAVE: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::S);
const SAVE_AS: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND.plus(Modifiers::SHIFT), Key::S);
const EXPORT: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::E);
const UNDO: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
const REDO: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND.plus(Modifiers::SHIFT), Key::Z);
const DUPLICATE: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::D);
const DELETE: KeyboardShortcut = KeyboardShortcut::new(Modifiers::NONE, Key::Delete);
const HIDE: KeyboardShortcut = KeyboardShortcut::new(Modifiers::NONE, Key::H);
const SELECT_NONE: KeyboardShortcut = KeyboardShortcut::new(Modifiers::NONE, Key::Escape);
const NEW: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::N);
const SELECT_ALL: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::A);
/// The gizmos by key (Maya's and Unity's W, E, R).
const GIZMO_KEYS: [(Mode, Key); 3] = [(Mode::Translate, Key::W), (Mode::Rotate, Key::E), (Mode::Scale, Key::R)];

/// The diagnostic views by number key, in `View::ALL`'s order.
const VIEW_KEYS: [Key; 6] = [Key::Num1, Key::Num2, Key::Num3, Key::Num4, Key::Num5, Key::Num6];

/// What the shortcut sheet lists: keys, then what they do.
const SHORTCUTS: [(&str, &str); 22] = [
    ("Ctrl+N", "new scene"),
    ("Ctrl+O", "open a scene or model"),
    ("Ctrl+S", "save"),
    ("Ctrl+Shift+S", "save as"),
    ("Ctrl+E", "export the image"),
    ("Ctrl+Z / Ctrl+Shift+Z", "undo / redo"),
    ("Ctrl+D", "duplicate the selected object"),
    ("Delete", "delete the selected object or light"),
    ("H", "hide / show the selected object"),
    ("Escape", "select nothing"),
    ("Ctrl+A", "select every object"),
    ("Shift + click", "add an object to the selection, or take it out"),
    ("F", "frame the scene"),
    ("S", "cycle shading: per mesh, all flat, all smooth"),
    ("W / E / R", "gizmo: move, rotate, scale (Ctrl while dragging snaps)"),
    ("1-6", "shaded, normals, geometric normals, depth, albedo, cost view"),
    ("F1", "this sheet"),
    ("left drag", "orbit"),
    ("middle drag, Shift + left drag", "pan"),
    ("wheel", "dolly"),
    ("Alt + click", "inspect the pixel's rays"),
    ("Ctrl + click", "focus on the surface (with an aperture)"),
];

fn sheet_id() -> egui::Id {
    egui::Id::unique("glint-shortcut-sheet")
}

/// A menu item with its shortcut shown beside it.
fn item(ui: &mut Ui, text: &str, shortcut: Option<&KeyboardShortcut>) -> bool {
    let mut b = egui::Button::new(text);
    if let Some(s) = shortcut {
        b = b.shortcut_text(ui.ctx().format_shortcut(s));
    }
    ui.add(b).clicked()
}

impl GlintApp {
    pub(super) fn menu_ui(&mut self, ui: &mut Ui) {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| self.file_menu(ui));
            ui.menu_button("Edit", |ui| {
                if item(ui, "Undo", Some(&UNDO)) {
                    self.ask(Command::Undo);
                }
                if item(ui, "Redo", Some(&REDO)) {
                    self.ask(Command::Redo);
                }
                ui.separator();
                if item(ui, "Duplicate", Some(&DUPLICATE)) {
                    self.ask(Command::Duplicate);
                }
                if item(ui, "Delete", Some(&DELETE)) {
                    self.ask(Command::Delete);
                }
                if item(ui, "Hide / Show", Some(&HIDE)) {
                    self.ask(Command::ToggleVisible);
                }
                if item(ui, "Select All", Some(&SELECT_ALL)) {
                    self.ask(Command::SelectAll);
                }
                if item(ui, "Select None", Some(&SELECT_NONE)) {
                    self.ask(Command::SelectNone);
                }
            });
            ui.menu_button("View", |ui| self.view_menu(ui));
            ui.menu_button("Render", |ui| self.render_menu(ui));
            ui.menu_button("Help", |ui| {
                if item(
                    ui,
                    "Keyboard shortcuts",
                    Some(&KeyboardShortcut::new(Modifiers::NONE, Key::F1)),
                ) {
                    toggle_sheet(ui.ctx());
                }
                ui.label(format!("Glint {}", env!("CARGO_PKG_VERSION")));
            });
        });
    }

    fn file_menu(&mut self, ui: &mut Ui) {
        if item(ui, "New", Some(&NEW)) {
            self.ask(Command::New);
        }
        if item(ui, "Open…", Some(&OPEN)) {
            self.ask(Command::Open);
        }
        ui.add_enabled_ui(!self.doc.recent.is_empty(), |ui| {
            ui.menu_button("Open Recent", |ui| {
                for p in self.doc.recent.clone() {
                    let name = p
                        .file_name()
                        .map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned());
                    if ui.button(name).on_hover_text(p.display().to_string()).clicked() {
                        self.ask(Command::OpenFile(p));
                    }
                }
            });
        });
        if item(ui, "Import Model…", None) {
            self.ask(Command::ImportModel);
        }
        if item(ui, "Reload", None) {
            self.ask(Command::Reload);
        }
        ui.separator();
        if item(ui, "Save", Some(&SAVE)) {
            self.ask(Command::Save);
        }
        if item(ui, "Save As…", Some(&SAVE_AS)) {
            self.ask(Command::SaveAs);
        }
        ui.separator();
        if item(ui, "Export Image…", Some(&EXPORT)) {
            self.ask(Command::ExportImage);
        }
        if item(ui, "Render Final…", None) {
            self.ask(Command::RenderFinal);
        }
        ui.separator();
        if item(ui, "Quit", None) {
            // The close request goes through the unsaved-changes guard like the window's.
            ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    fn view_menu(&mut self, ui: &mut Ui) {
        if item(ui, "Frame All", Some(&KeyboardShortcut::new(Modifiers::NONE, Key::F))) {
            self.ask(Command::FrameAll);
        }
        if item(ui, "Frame Selected", None) {
            self.ask(Command::FrameSelected);
        }
        if item(ui, "Reset Camera", None) {
            self.ask(Command::ResetCamera);
        }
        ui.separator();
        for (v, key) in View::ALL.into_iter().zip(VIEW_KEYS) {
            let shortcut = ui.ctx().format_shortcut(&KeyboardShortcut::new(Modifiers::NONE, key));
            let text = view_title(v);
            if ui
                .add(egui::Button::selectable(self.doc.desc().render.view == v, text).shortcut_text(shortcut))
                .clicked()
            {
                self.ask(Command::View(v));
            }
        }
        ui.separator();
        ui.menu_button("Pixel size", |ui| {
            for p in super::viewport::PixelSize::ALL {
                if ui
                    .add(egui::Button::selectable(self.pixel_size == p, p.label()))
                    .clicked()
                {
                    self.pixel_size = p;
                }
            }
        });
        ui.checkbox(&mut self.show_camera_frame, "Camera frame");
        ui.menu_button("Gizmo", |ui| {
            for (mode, key) in GIZMO_KEYS {
                let text = match mode {
                    Mode::Translate => "Move",
                    Mode::Rotate => "Rotate",
                    Mode::Scale => "Scale",
                };
                let shortcut = ui.ctx().format_shortcut(&KeyboardShortcut::new(Modifiers::NONE, key));
                if ui
                    .add(egui::Button::selectable(self.gizmo_mode == mode, text).shortcut_text(shortcut))
                    .clicked()
                {
                    self.ask(Command::Gizmo(mode));
                }
            }
            ui.checkbox(&mut self.gizmo_local, "Local axes");
        });
        ui.menu_button("Panels", |ui| {
            ui.checkbox(&mut self.show_file_bar, "Toolbar");
            ui.checkbox(&mut self.show_inspector, "Inspector");
            ui.checkbox(&mut self.show_tools, "Tools");
        });
    }

    fn render_menu(&mut self, ui: &mut Ui) {
        self.doc.edit(Edit::Render, |d| render_menu_ui(ui, &mut d.render));
    }

    /// Every keyboard shortcut the menus list. The ones with Ctrl act even while a text
    /// field has the keyboard, the single keys only when none has.
    pub(super) fn shortcuts(&mut self, ctx: &Context) {
        let pressed = |s: &KeyboardShortcut| ctx.input_mut(|i| i.consume_shortcut(s));
        // Each Shift variant first: Ctrl+S and Ctrl+Z would also take Ctrl+Shift+S and Z.
        if pressed(&SAVE_AS) {
            self.ask(Command::SaveAs);
        }
        if pressed(&REDO) {
            self.ask(Command::Redo);
        }
        if pressed(&UNDO) {
            self.ask(Command::Undo);
        }
        if pressed(&SAVE) {
            self.ask(Command::Save);
        }
        if pressed(&OPEN) {
            self.ask(Command::Open);
        }
        if pressed(&NEW) {
            self.ask(Command::New);
        }
        if pressed(&EXPORT) {
            self.ask(Command::ExportImage);
        }
        if pressed(&DUPLICATE) {
            self.ask(Command::Duplicate);
        }
        if !ctx.egui_wants_keyboard_input() && pressed(&SELECT_ALL) {
            self.ask(Command::SelectAll);
        }
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        let unmodified = |key| ctx.input(|i| i.key_pressed(key) && i.modifiers.is_none());
        if ctx.input(|i| i.key_pressed(Key::F)) {
            self.ask(Command::FrameAll);
        }
        if unmodified(Key::S) {
            self.ask(Command::CycleShading);
        }
        if ctx.input(|i| i.key_pressed(Key::F1)) {
            toggle_sheet(ctx);
        }
        if pressed(&DELETE) {
            self.ask(Command::Delete);
        }
        if pressed(&HIDE) {
            self.ask(Command::ToggleVisible);
        }
        if pressed(&SELECT_NONE) {
            self.ask(Command::SelectNone);
        }
        for (v, key) in View::ALL.into_iter().zip(VIEW_KEYS) {
            if unmodified(key) {
                self.ask(Command::View(v));
            }
        }
        for (mode, key) in GIZMO_KEYS {
            if unmodified(key) {
                self.ask(Command::Gizmo(mode));
            }
        }
    }

    /// The shortcut sheet (Help > Keyboard shortcuts, F1), while it is open.
    pub(super) fn shortcut_sheet(&self, ctx: &Context) {
        let mut open = ctx.data(|d| d.get_temp::<bool>(sheet_id()).unwrap_or(false));
        if open {
            egui::Window::new("Keyboard shortcuts")
                .open(&mut open)
                .resizable(false)
                .show(ctx, |ui| {
                    egui::Grid::new("glint-shortcuts").striped(true).show(ui, |ui| {
                        for (keys, what) in SHORTCUTS {
                            ui.label(keys);
                            ui.label(what);
                            ui.end_row();
                        }
                    });
                });
            ctx.data_mut(|d| d.insert_temp(sheet_id(), open));
        }
    }
}

fn toggle_sheet(ctx: &Context) {
    ctx.data_mut(|d| {
        let open = d.get_temp::<bool>(sheet_id()).unwrap_or(false);
        d.insert_temp(sheet_id(), !open);
    });
}

/// A view's name as a menu shows it.
fn view_title(v: View) -> &'static str {
    match v {
        View::Shaded => "Shaded",
        View::Normals => "Normals",
        View::GeometricNormals => "Geometric normals",
        View::Depth => "Depth",
        View::Albedo => "Albedo",
        View::Cost => "Traversal cost",
    }
}

/// Render > integrator, samples per pixel and adaptive sampling.
fn render_menu_ui(ui: &mut Ui, r: &mut RenderDesc) {
    for (integrator, text) in [
        (Integrator::Whitted, "Whitted ray tracing"),
        (Integrator::Path, "Path tracing"),
    ] {
        if ui
            .add(egui::Button::selectable(r.integrator == integrator, text))
            .clicked()
        {
            r.integrator = integrator;
        }
    }
    ui.separator();
    ui.horizontal(|ui| {
        let l = ui.label("Samples per pixel");
        ui.add(egui::DragValue::new(&mut r.spp).range(1..=1u32 << 20))
            .labelled_by(l.id);
    });
    let mut adaptive = r.adaptive_threshold > 0.0;
    if ui.checkbox(&mut adaptive, "Adaptive sampling").changed() {
        // The threshold the shipped path scenes use; the inspector's field refines it.
        r.adaptive_threshold = if adaptive { 0.01 } else { 0.0 };
    }
}
