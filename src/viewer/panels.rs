//! The viewer's panels: file bar, inspector (camera, objects, materials, lights, render
//! settings), status bar and the viewport with its mouse navigation and selection overlay.
//! Each section edits its part of the description through `Document::edit`, naming the part
//! (the camera, one material, one light, ...); the frame loop sends the recorded edits on.

use super::app::{DialogPurpose, GlintApp, Selection};
use super::camera_ctl;
use super::commands::Command;
use super::document::Edit;
use crate::scene::camera::Camera;
use crate::scene_desc::{
    CameraDesc, EnvironmentDesc, Integrator, LightDesc, LightKind, MaterialDesc, MaterialKind, ObjectDesc, ObjectKind,
    RenderDesc, Scale, Shading, ShadingOverride,
};
use egui::{Color32, DragValue, Pos2, Rect, Sense, Stroke, Ui, Vec2};
use glam::{DVec3, Vec3};
use std::path::{Path, PathBuf};

const SELECT_COLOR: Color32 = Color32::from_rgb(255, 160, 40);

/// A labelled number field (the label names the widget for screen readers and tests).
fn num<N: egui::emath::Numeric>(ui: &mut Ui, label: &str, v: &mut N, speed: f64, range: std::ops::RangeInclusive<N>) {
    ui.horizontal(|ui| {
        let l = ui.label(label);
        ui.add(DragValue::new(v).speed(speed).range(range)).labelled_by(l.id);
    });
}

/// Three fields named `label x`, `label y`, `label z` for screen readers and tests.
/// Three drag values: positions (f64) range over the coordinates a scene file allows,
/// directions and sizes (f32) over +-1e6.
fn xyz<T: egui::emath::Numeric>(ui: &mut Ui, label: &str, v: &mut [T; 3], speed: f64) {
    let limit = if T::INTEGRAL || std::mem::size_of::<T>() < 8 {
        1e6
    } else {
        crate::scene_desc::MAX_COORDINATE
    };
    let names = ["x", "y", "z"].map(|a| format!("{label} {a}"));
    ui.horizontal(|ui| {
        ui.label(label);
        for (c, n) in v.iter_mut().zip(&names) {
            let r = ui
                .add(DragValue::new(c).speed(speed).range(-limit..=limit))
                .on_hover_text(n.as_str());
            name_widget(ui, &r, n);
        }
    });
}

/// Gives an unlabelled widget an accessible name (what screen readers and tests find it by).
fn name_widget(ui: &Ui, r: &egui::Response, name: &str) {
    ui.ctx().accesskit_node_builder(r.id, |b| b.set_label(name));
}

fn color(ui: &mut Ui, label: &str, rgb: &mut [f32; 3], max: f32) {
    ui.horizontal(|ui| {
        ui.label(label);
        if max <= 1.0 {
            ui.color_edit_button_rgb(rgb);
        }
        for (c, n) in rgb.iter_mut().zip(["red", "green", "blue"]) {
            let name = format!("{label} {n}");
            let r = ui
                .add(DragValue::new(c).speed(0.005).range(0.0..=max))
                .on_hover_text(name.as_str());
            name_widget(ui, &r, &name);
        }
    });
}

impl GlintApp {
    pub(super) fn panels_ui(&mut self, ui: &mut Ui) {
        egui::Panel::top("glint-menu").show(ui, |ui| self.menu_ui(ui));
        if self.show_file_bar {
            egui::Panel::top("glint-files").show(ui, |ui| self.files_ui(ui));
        }
        egui::Panel::bottom("glint-status").show(ui, |ui| self.status_ui(ui));
        if self.show_inspector {
            self.inspector_panel(ui);
        }
        if self.show_tools {
            self.tools_panel(ui);
        }
        egui::CentralPanel::default().show(ui, |ui| self.viewport_ui(ui));
    }

    fn inspector_panel(&mut self, ui: &mut Ui) {
        egui::Panel::left("glint-inspector")
            .resizable(true)
            .default_size(330.0)
            .show(ui, |ui| {
                // Full width, not shrunk to the content: numbers that change length as an
                // object is dragged would otherwise move the panel's edge back and forth.
                egui::ScrollArea::vertical()
                    .auto_shrink([false, true])
                    .show(ui, |ui| self.inspector_ui(ui));
            });
    }

    fn tools_panel(&mut self, ui: &mut Ui) {
        egui::Panel::right("glint-tools")
            .resizable(true)
            .default_size(270.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical()
                    .id_salt("glint-tools-scroll")
                    .auto_shrink([false, true])
                    .show(ui, |ui| {
                        egui::CollapsingHeader::new("Compare")
                            .default_open(true)
                            .show(ui, |ui| self.compare_ui(ui));
                        egui::CollapsingHeader::new("Statistics")
                            .default_open(true)
                            .show(ui, |ui| self.stats_ui(ui));
                        egui::CollapsingHeader::new("Ray tree")
                            .default_open(true)
                            .show(ui, |ui| self.ray_tree_ui(ui));
                        egui::CollapsingHeader::new("Log")
                            .default_open(true)
                            .show(ui, |ui| self.log.log_ui(ui));
                    });
            });
    }

    /// The toolbar: what the File and Edit menus do most, as buttons (no path is typed here:
    /// each file is chosen in a dialog), the shading switch, and the last error.
    fn files_ui(&mut self, ui: &mut Ui) {
        ui.horizontal_wrapped(|ui| {
            let idle = !self.dialogs.is_busy();
            if ui.add_enabled(idle, egui::Button::new("Open…")).clicked() {
                self.ask(Command::Open);
            }
            if ui.button("Reload").clicked() {
                self.ask(Command::Reload);
            }
            if ui.button("Save").clicked() {
                self.ask(Command::Save);
            }
            if ui.add_enabled(idle, egui::Button::new("Save As…")).clicked() {
                self.ask(Command::SaveAs);
            }
            ui.separator();
            if ui
                .add_enabled(self.doc.history.can_undo(), egui::Button::new("Undo"))
                .clicked()
            {
                self.ask(Command::Undo);
            }
            if ui
                .add_enabled(self.doc.history.can_redo(), egui::Button::new("Redo"))
                .clicked()
            {
                self.ask(Command::Redo);
            }
            ui.separator();
            ui.label("shading (S):");
            self.doc.edit(Edit::Render, |d| {
                let s = &mut d.render.shading;
                ui.radio_value(s, ShadingOverride::Auto, "per mesh");
                ui.radio_value(s, ShadingOverride::Flat, "all flat");
                ui.radio_value(s, ShadingOverride::Smooth, "all smooth");
            });
            ui.separator();
            if ui.add_enabled(idle, egui::Button::new("Export Image…")).clicked() {
                self.ask(Command::ExportImage);
            }
            if ui.button("Render Final…").clicked() {
                self.ask(Command::RenderFinal);
            }
        });
        if let Some(e) = self.error.clone() {
            ui.horizontal(|ui| {
                ui.colored_label(Color32::from_rgb(255, 110, 110), format!("Error: {e}"));
                if ui.small_button("dismiss").clicked() {
                    self.error = None;
                }
            });
        }
    }

    fn status_ui(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| {
            match &self.render.status {
                Some(s) => {
                    let state = if s.converged {
                        "converged".to_string()
                    } else {
                        format!("rendering {}", s.pass.label())
                    };
                    ui.label(format!(
                        "{state} | pass {}/{} | {}/{} spp | {:.2} s | {:.2} Mrays/s",
                        s.pass_index + 1,
                        s.pass_count,
                        s.spp_reached,
                        s.spp_target,
                        s.elapsed_s,
                        s.mrays_per_s
                    ));
                }
                None if self.render.scene.is_some() => {
                    ui.label("rendering preview");
                }
                None => {
                    ui.label("loading scene");
                }
            }
            ui.add(
                egui::ProgressBar::new(self.render.progress.fraction())
                    .desired_width(160.0)
                    .show_percentage(),
            );
            let size = match self.effective_pixel_size() {
                super::viewport::PixelSize::Scene => "scene resolution".to_string(),
                p => format!("pixel size {}", p.label()),
            };
            ui.label(format!(
                "{}x{} ({size})",
                self.render.image.width, self.render.image.height
            ));
            if let Some(t) = self.render.builder.busy_since {
                ui.spinner();
                let loading = self.render.builder.loading.lock().ok().and_then(|l| l.clone());
                match loading {
                    Some((file, fraction)) => {
                        ui.label(format!("reading {file}"));
                        ui.add(
                            egui::ProgressBar::new(fraction as f32)
                                .desired_width(120.0)
                                .show_percentage(),
                        );
                    }
                    None => {
                        ui.label(format!("building scene {:.1} s", t.elapsed().as_secs_f32()));
                    }
                }
            }
            for t in &self.tasks {
                ui.label(format!(
                    "{}: {:.0}% ({:.0} s)",
                    t.label,
                    t.progress() * 100.0,
                    t.started.elapsed().as_secs_f32()
                ));
            }
            if let Some(m) = self.messages.last() {
                ui.weak(m.as_str());
            }
        });
    }

    fn inspector_ui(&mut self, ui: &mut Ui) {
        egui::CollapsingHeader::new("Camera").default_open(true).show(ui, |ui| {
            self.doc.edit(Edit::Camera, |d| camera_ui(ui, &mut d.camera));
            ui.horizontal(|ui| {
                if ui.button("Frame (F)").clicked() {
                    self.frame_scene();
                }
                if ui.button("Reset camera").clicked() {
                    self.reset_camera();
                }
            });
        });
        egui::CollapsingHeader::new("Objects")
            .default_open(true)
            .show(ui, |ui| self.objects_ui(ui));
        egui::CollapsingHeader::new("Materials")
            .default_open(true)
            .show(ui, |ui| self.materials_ui(ui));
        egui::CollapsingHeader::new("Lights")
            .default_open(true)
            .show(ui, |ui| self.lights_ui(ui));
        egui::CollapsingHeader::new("Environment")
            .default_open(true)
            .show(ui, |ui| self.environment_ui(ui));
        egui::CollapsingHeader::new("Render settings")
            .default_open(true)
            .show(ui, |ui| self.render_ui(ui));
    }

    /// The outliner: every object with its visibility (hidden objects are not rendered) and
    /// its name, selected by a click here or in the viewport.
    fn objects_ui(&mut self, ui: &mut Ui) {
        for i in 0..self.doc.desc().objects.len() {
            let name = self.doc.desc().objects[i].display_name(i);
            ui.horizontal(|ui| {
                let mut visible = self.doc.desc().objects[i].visible != Some(false);
                let r = ui
                    .checkbox(&mut visible, "")
                    .on_hover_text("shown in the render (uncheck to hide)");
                name_widget(ui, &r, &format!("visible {name}"));
                if r.changed() {
                    // Shown is the default: a shown object writes no key.
                    self.doc.edit_object(i, |o| o.visible = (!visible).then_some(false));
                }
                let text = if visible {
                    egui::RichText::new(name)
                } else {
                    egui::RichText::new(name).weak().italics()
                };
                let selected = self.doc.selected_objects().contains(&i);
                let r = ui.selectable_label(selected, text);
                if r.clicked() {
                    if ui.input(|inp| inp.modifiers.shift) {
                        self.doc.toggle_selected(i);
                    } else {
                        self.doc.select_objects(&[i]);
                    }
                }
            });
        }
        ui.horizontal(|ui| {
            if ui.button("Add sphere").clicked() {
                let added = self.doc.edit(Edit::Structure, |d| {
                    let material = match d.materials.first() {
                        Some(m) => m.name.clone(),
                        None => {
                            d.materials.push(MaterialDesc::lambert("default", [0.8; 3]));
                            "default".to_string()
                        }
                    };
                    d.objects.push(ObjectDesc::sphere(d.camera.look_at, 0.5, &material));
                    d.objects.len() - 1
                });
                self.doc.selection = Selection::Object(added);
            }
            if let Selection::Object(_) = self.doc.selection {
                if ui.button("Duplicate object").clicked() {
                    self.duplicate_selected();
                }
                if ui.button("Remove object").clicked() {
                    self.delete_selected();
                }
            }
        });
        if ui
            .add_enabled(!self.dialogs.is_busy(), egui::Button::new("Import model…"))
            .on_hover_text("Add an OBJ or glTF file to the scene as an object")
            .clicked()
        {
            self.ask_path(DialogPurpose::ImportModel);
        }
        let selected = self.doc.selected_objects();
        if selected.len() > 1 {
            ui.separator();
            ui.label(format!(
                "{} objects selected: the gizmo moves them together; Duplicate, Delete and Hide act on all",
                selected.len()
            ));
        } else if let Some(&i) = selected.first() {
            ui.separator();
            self.object_inspector_ui(ui, i);
        }
    }

    /// Adds an OBJ file as a mesh object (built off the UI thread like every edit).
    pub(super) fn add_mesh(&mut self, path: &str) {
        let abs = std::path::absolute(path).unwrap_or_else(|_| PathBuf::from(path));
        let object = ObjectDesc::mesh(&abs.display().to_string(), None, Shading::Smooth);
        let added = self.doc.edit(Edit::Structure, |d| {
            d.objects.push(object);
            d.objects.len() - 1
        });
        self.doc.selection = Selection::Object(added);
    }

    fn object_inspector_ui(&mut self, ui: &mut Ui, i: usize) {
        let names: Vec<String> = self.doc.desc().materials.iter().map(|m| m.name.clone()).collect();
        self.doc.edit_object(i, |o| object_ui(ui, i, o, &names));
    }

    fn materials_ui(&mut self, ui: &mut Ui) {
        for i in 0..self.doc.desc().materials.len() {
            let name = self.doc.desc().materials[i].name.clone();
            if ui
                .selectable_label(self.doc.selection == Selection::Material(i), name)
                .clicked()
            {
                self.doc.selection = Selection::Material(i);
            }
        }
        ui.horizontal(|ui| {
            if ui.button("Add material").clicked() {
                let m = MaterialDesc::lambert(&self.unique_material_name("material"), [0.8; 3]);
                self.add_material(m);
            }
            if let Selection::Material(i) = self.doc.selection {
                if ui.button("Duplicate material").clicked() {
                    let mut m = self.doc.desc().materials[i].clone();
                    m.name = self.unique_material_name(&m.name);
                    self.add_material(m);
                }
                if ui.button("Remove material").clicked() {
                    let name = self.doc.desc().materials[i].name.clone();
                    let users = self
                        .doc
                        .desc()
                        .objects
                        .iter()
                        .filter(|o| o.material.as_deref() == Some(&name))
                        .count();
                    if users > 0 {
                        self.error = Some(format!(
                            "material \"{name}\" is used by {users} object(s); reassign them first"
                        ));
                    } else {
                        self.doc.edit(Edit::Structure, |d| d.materials.remove(i));
                        self.doc.selection = Selection::None;
                    }
                }
            }
        });
        if let Selection::Material(i) = self.doc.selection
            && i < self.doc.desc().materials.len()
        {
            ui.separator();
            self.material_inspector_ui(ui, i);
        }
    }

    /// Adds material `m` and selects it.
    fn add_material(&mut self, m: MaterialDesc) {
        let added = self.doc.edit(Edit::Structure, |d| {
            d.materials.push(m);
            d.materials.len() - 1
        });
        self.doc.selection = Selection::Material(added);
    }

    /// Adds light `l` and selects it.
    fn add_light(&mut self, l: LightDesc) {
        let added = self.doc.edit(Edit::Structure, |d| {
            d.lights.push(l);
            d.lights.len() - 1
        });
        self.doc.selection = Selection::Light(added);
    }

    fn unique_material_name(&self, base: &str) -> String {
        (1..)
            .map(|k| format!("{base} {k}"))
            .find(|n| self.doc.desc().materials.iter().all(|m| &m.name != n))
            .unwrap_or_else(|| base.to_string())
    }

    fn material_inspector_ui(&mut self, ui: &mut Ui, i: usize) {
        let old_name = self.doc.desc().materials[i].name.clone();
        let mut name = old_name.clone();
        ui.horizontal(|ui| {
            let l = ui.label("material name");
            ui.text_edit_singleline(&mut name).labelled_by(l.id);
        });
        let taken = self
            .doc
            .desc()
            .materials
            .iter()
            .enumerate()
            .any(|(j, m)| j != i && m.name == name);
        if name != old_name && !name.is_empty() && !taken {
            // Renaming keeps the objects that use the material pointing at it.
            self.doc.edit(Edit::Structure, |d| {
                for o in &mut d.objects {
                    if o.material.as_deref() == Some(&old_name) {
                        o.material = Some(name.clone());
                    }
                }
                d.materials[i].name = name;
            });
        }
        let browse = self.doc.edit_material(i, |m| material_ui(ui, m)) == Some(true);
        if browse {
            self.ask_path(DialogPurpose::AlbedoTexture(i));
        }
    }

    fn lights_ui(&mut self, ui: &mut Ui) {
        for i in 0..self.doc.desc().lights.len() {
            let l = &self.doc.desc().lights[i];
            let name = l
                .name
                .clone()
                .unwrap_or_else(|| format!("{:?} light {i}", l.kind).to_lowercase());
            if ui
                .selectable_label(self.doc.selection == Selection::Light(i), name)
                .clicked()
            {
                self.doc.selection = Selection::Light(i);
            }
        }
        ui.horizontal(|ui| {
            if ui.button("Add point light").clicked() {
                let at = DVec3::from(self.doc.desc().camera.look_at) + DVec3::new(0.0, 3.0, 0.0);
                self.add_light(LightDesc {
                    kind: LightKind::Point,
                    name: None,
                    position: Some(at.to_array()),
                    direction: None,
                    radius: None,
                    edge_u: None,
                    edge_v: None,
                    color: [1.0; 3],
                    intensity: 20.0,
                });
            }
            if ui.button("Add directional light").clicked() {
                self.add_light(LightDesc {
                    kind: LightKind::Directional,
                    name: None,
                    position: None,
                    direction: Some([-0.3, -1.0, -0.4]),
                    radius: None,
                    edge_u: None,
                    edge_v: None,
                    color: [1.0; 3],
                    intensity: 1.0,
                });
            }
            if ui.button("Add sphere light").clicked() {
                let at = DVec3::from(self.doc.desc().camera.look_at) + DVec3::new(0.0, 3.0, 0.0);
                self.add_light(LightDesc {
                    kind: LightKind::Sphere,
                    name: None,
                    position: Some(at.to_array()),
                    direction: None,
                    radius: Some(0.5),
                    edge_u: None,
                    edge_v: None,
                    color: [1.0; 3],
                    intensity: 20.0,
                });
            }
            if let Selection::Light(_) = self.doc.selection
                && ui.button("Remove light").clicked()
            {
                self.delete_selected();
            }
        });
        if let Selection::Light(i) = self.doc.selection
            && i < self.doc.desc().lights.len()
        {
            ui.separator();
            self.doc.edit_light(i, |l| light_ui(ui, l));
        }
    }

    fn render_ui(&mut self, ui: &mut Ui) {
        let viewport = self.viewport_avail();
        self.doc.edit(Edit::Render, |d| {
            let background_seen = d.environment.is_none();
            render_settings_ui(ui, &mut d.render, background_seen, viewport);
        });
        let mut threads = self.render.threads;
        num(ui, "threads (0 = all)", &mut threads, 0.1, 0..=256);
        if threads != self.render.threads {
            self.render.threads = threads;
            self.start_render();
        }
    }

    /// The `[environment]`: none (the background is seen and lights nothing), a constant sky
    /// or a latitude-longitude map, with its intensity and rotation.
    fn environment_ui(&mut self, ui: &mut Ui) {
        let browse = self.doc.edit(Edit::Environment, |d| {
            let background = d.render.background;
            environment_fields_ui(ui, &mut d.environment, background)
        });
        if browse {
            self.ask_path(DialogPurpose::EnvironmentMap);
        }
    }

    fn viewport_ui(&mut self, ui: &mut Ui) {
        let avail = ui.available_rect_before_wrap();
        self.fit_viewport(ui.ctx().content_rect(), avail, ui.ctx().pixels_per_point());
        // The image scaled to fit: it fills the viewport when its size follows the viewport's,
        // and is letterboxed at the scene's resolution.
        let (w, h) = (
            self.render.image.width.max(1) as f32,
            self.render.image.height.max(1) as f32,
        );
        let scale = (avail.width() / w).min(avail.height() / h).max(0.01);
        let rect = Rect::from_center_size(avail.center(), Vec2::new(w * scale, h * scale));
        self.viewport_rect = Some(rect);
        let response = ui.allocate_rect(rect, Sense::click_and_drag());
        if let Some(t) = self.render.image.texture() {
            ui.painter().image(
                t.id(),
                rect,
                Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
                Color32::WHITE,
            );
        }
        self.compare_viewport_ui(ui, rect);
        self.camera_frame_ui(ui, rect);
        // A gizmo takes a drag that starts on one of its handles.
        let film = |p: Pos2| ((p.x - rect.min.x) / scale, (p.y - rect.min.y) / scale);
        if response.drag_started()
            && let Some(origin) = ui.input(|i| i.pointer.press_origin())
        {
            self.begin_gizmo_drag(film(origin));
        }
        if let Some(p) = response.interact_pointer_pos()
            && response.dragged()
        {
            let snap = ui.input(|i| i.modifiers.command);
            self.update_gizmo_drag(film(p), snap);
        }
        if response.drag_stopped() {
            self.end_gizmo_drag();
        }
        // Navigation.
        if response.dragged() && self.gizmo_drag.is_none() {
            let d = response.drag_delta();
            let shift = ui.input(|i| i.modifiers.shift);
            let was = self.camera_dragging;
            self.camera_dragging = true;
            if !was && self.render.scene.is_some() {
                // Switch the running job to previews right away.
                self.start_render();
            }
            if response.dragged_by(egui::PointerButton::Middle) || shift {
                self.doc.edit(Edit::Camera, |s| {
                    camera_ctl::pan(&mut s.camera, d.x, d.y, rect.height())
                });
            } else if response.dragged_by(egui::PointerButton::Primary) {
                self.doc
                    .edit(Edit::Camera, |s| camera_ctl::orbit(&mut s.camera, d.x, d.y));
            }
        }
        if response.drag_stopped() {
            self.camera_dragging = false;
            // Refine the final position (unless its build is still on the way).
            if self.render.builder.busy_since.is_none() {
                self.start_render();
            }
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta().y);
            if scroll != 0.0 {
                self.doc
                    .edit(Edit::Camera, |s| camera_ctl::dolly(&mut s.camera, scroll * 0.002));
            }
        }
        if response.clicked()
            && let Some(p) = response.interact_pointer_pos()
        {
            let fx = (p.x - rect.min.x) / scale;
            let fy = (p.y - rect.min.y) / scale;
            if self.ray_tree.inspect_mode || ui.input(|i| i.modifiers.alt) {
                self.inspect_at(fx, fy);
            } else if ui.input(|i| i.modifiers.command) {
                self.focus_at(fx, fy);
            } else if ui.input(|i| i.modifiers.shift) {
                self.pick_toggle(fx, fy);
            } else {
                self.pick(fx, fy);
            }
        }
        let selected = self.doc.selected_objects();
        if let (false, Some(scene)) = (selected.is_empty(), self.render.scene.clone()) {
            self.outline.follow(&scene, &self.wake);
            self.outline.paint(ui, &scene, &selected, rect, SELECT_COLOR);
        }
        self.overlay_ui(ui, rect, scale);
        self.gizmo_ui(ui, rect, scale, response.hover_pos().map(film));
        self.log_gizmo(rect, scale);
        self.ray_tree_overlay_ui(ui, rect, scale);
        self.log.toasts_ui(ui.ctx(), avail);
    }

    /// The final render's frame over the viewport, the outside dimmed (View > Camera
    /// frame): where a still taken now would be cropped.
    fn camera_frame_ui(&self, ui: &Ui, rect: Rect) {
        let Some(fit) = self.viewport_fit.filter(|_| self.show_camera_frame) else {
            return;
        };
        let r = &self.doc.desc().render;
        let (fw, fh) = super::viewport::camera_frame(&fit, (r.width, r.height), self.doc.desc().camera.vfov_deg);
        let frame = Rect::from_center_size(rect.center(), Vec2::new(rect.width() * fw, rect.height() * fh));
        let painter = ui.painter_at(rect);
        let dim = Color32::from_black_alpha(110);
        for outside in [
            Rect::from_min_max(rect.min, Pos2::new(rect.max.x, frame.min.y)),
            Rect::from_min_max(Pos2::new(rect.min.x, frame.max.y), rect.max),
            Rect::from_min_max(Pos2::new(rect.min.x, frame.min.y), Pos2::new(frame.min.x, frame.max.y)),
            Rect::from_min_max(Pos2::new(frame.max.x, frame.min.y), Pos2::new(rect.max.x, frame.max.y)),
        ] {
            if outside.width() > 0.5 && outside.height() > 0.5 {
                painter.rect_filled(outside, 0.0, dim);
            }
        }
        painter.rect_stroke(
            frame,
            0.0,
            Stroke::new(1.0, Color32::from_white_alpha(160)),
            egui::StrokeKind::Inside,
        );
    }

    /// Marks a selected light with a glyph (objects get their outline, `outline.rs`).
    fn overlay_ui(&self, ui: &Ui, rect: Rect, scale: f32) {
        let Some(scene) = &self.render.scene else { return };
        let cam: Camera = scene.camera;
        let to_screen = |p: Vec3| cam.project(p).map(|(x, y)| rect.min + Vec2::new(x, y) * scale);
        // The description's positions in the built scene's frame (see `Scene::origin`).
        let local = |p: [f64; 3]| (DVec3::from(p) - scene.origin).as_vec3();
        let painter = ui.painter_at(rect);
        let stroke = Stroke::new(2.0, SELECT_COLOR);
        if let Selection::Light(i) = self.doc.selection {
            let Some(l) = self.doc.desc().lights.get(i) else { return };
            match (l.kind, l.position, l.direction) {
                (LightKind::Quad, Some(p), _) => {
                    let (u, v) = (
                        Vec3::from(l.edge_u.unwrap_or_default()),
                        Vec3::from(l.edge_v.unwrap_or_default()),
                    );
                    let c = local(p);
                    let corners = [
                        c - 0.5 * u - 0.5 * v,
                        c + 0.5 * u - 0.5 * v,
                        c + 0.5 * u + 0.5 * v,
                        c - 0.5 * u + 0.5 * v,
                    ];
                    for k in 0..4 {
                        if let (Some(a), Some(b)) = (to_screen(corners[k]), to_screen(corners[(k + 1) % 4])) {
                            painter.line_segment([a, b], stroke);
                        }
                    }
                }
                (LightKind::Point | LightKind::Sphere, Some(p), _) => {
                    if let Some(c) = to_screen(local(p)) {
                        painter.circle_stroke(c, 7.0, stroke);
                        for k in 0..8 {
                            let a = k as f32 * std::f32::consts::TAU / 8.0;
                            let d = Vec2::angled(a);
                            painter.line_segment([c + d * 10.0, c + d * 15.0], stroke);
                        }
                    }
                }
                (LightKind::Directional, _, Some(d)) => {
                    let target = local(self.doc.desc().camera.look_at);
                    let dir = Vec3::from(d).normalize_or_zero();
                    let reach = (target - cam.position).length() * 0.3;
                    if let (Some(a), Some(b)) = (to_screen(target - dir * reach), to_screen(target)) {
                        painter.arrow(a, b - a, stroke);
                    }
                }
                _ => {}
            }
        }
    }
}

/// The camera's fields.
fn camera_ui(ui: &mut Ui, c: &mut CameraDesc) {
    xyz(ui, "position", &mut c.position, 0.02);
    xyz(ui, "look at", &mut c.look_at, 0.02);
    xyz(ui, "up", &mut c.up, 0.01);
    num(ui, "vertical fov", &mut c.vfov_deg, 0.2, 1.0..=179.0);
    num(ui, "aperture radius", &mut c.aperture_radius, 0.001, 0.0..=1e3);
    let mut focus = c
        .focus_distance
        .unwrap_or_else(|| (DVec3::from(c.look_at) - DVec3::from(c.position)).length() as f32);
    num(ui, "focus distance", &mut focus, 0.01, 1e-3..=1e6);
    if c.focus_distance.is_some()
        || (focus - (DVec3::from(c.look_at) - DVec3::from(c.position)).length() as f32).abs() > 1e-6
    {
        c.focus_distance = Some(focus);
    }
    if c.aperture_radius > 0.0 {
        ui.label("Ctrl + click in the image focuses on that surface");
    }
}

/// One object's fields: name, material, placement, shading.
fn object_ui(ui: &mut Ui, i: usize, o: &mut ObjectDesc, names: &[String]) {
    let mut name = o.name.clone().unwrap_or_default();
    ui.horizontal(|ui| {
        let l = ui.label("object name");
        if ui.text_edit_singleline(&mut name).labelled_by(l.id).changed() {
            o.name = (!name.is_empty()).then_some(name);
        }
    });
    let is_mesh = o.kind == ObjectKind::Mesh;
    egui::ComboBox::new(("material", i), "material")
        .selected_text(o.material.clone().unwrap_or_else(|| "(from MTL)".into()))
        .show_ui(ui, |ui| {
            if is_mesh {
                ui.selectable_value(&mut o.material, None, "(from MTL)");
            }
            for n in names {
                ui.selectable_value(&mut o.material, Some(n.clone()), n.as_str());
            }
        });
    match o.kind {
        ObjectKind::Sphere => {
            let mut c = o.center.unwrap_or([0.0; 3]);
            xyz(ui, "centre", &mut c, 0.02);
            o.center = Some(c);
            let mut r = o.radius.unwrap_or(1.0);
            num(ui, "radius", &mut r, 0.01, 1e-4..=1e6);
            o.radius = Some(r);
        }
        ObjectKind::Mesh => {
            ui.label(o.path.clone().unwrap_or_default());
            let mut t = o.translate.unwrap_or([0.0; 3]);
            xyz(ui, "translate", &mut t, 0.02);
            if t != o.translate.unwrap_or([0.0; 3]) {
                o.translate = Some(t);
            }
            let mut r = o.rotate_deg.unwrap_or([0.0; 3]);
            xyz(ui, "rotate", &mut r, 0.5);
            if r != o.rotate_deg.unwrap_or([0.0; 3]) {
                o.rotate_deg = Some(r);
            }
            let old = o.scale.unwrap_or(Scale::Uniform(1.0));
            let mut s = old.as_vec();
            xyz(ui, "scale", &mut s, 0.01);
            for v in &mut s {
                // Zero scale is refused by the builder; keep the field usable instead.
                if v.abs() < 1e-4 {
                    *v = 1e-4f32.copysign(*v);
                }
            }
            if s != old.as_vec() {
                o.scale = Some(if s[0] == s[1] && s[1] == s[2] {
                    Scale::Uniform(s[0])
                } else {
                    Scale::PerAxis(s)
                });
            }
            let mut sh = o.shading.unwrap_or_default();
            ui.horizontal(|ui| {
                ui.label("shading");
                ui.radio_value(&mut sh, Shading::Flat, "flat");
                ui.radio_value(&mut sh, Shading::Smooth, "smooth");
            });
            if sh != o.shading.unwrap_or_default() {
                o.shading = Some(sh);
            }
        }
    }
}

/// One material's fields; whether its texture's "Choose…" was clicked.
fn material_ui(ui: &mut Ui, m: &mut MaterialDesc) -> bool {
    ui.horizontal(|ui| {
        ui.label("kind");
        ui.radio_value(&mut m.kind, MaterialKind::Lambert, "Lambert");
        ui.radio_value(&mut m.kind, MaterialKind::BlinnPhong, "Blinn-Phong");
        ui.radio_value(&mut m.kind, MaterialKind::Metal, "metal");
        ui.radio_value(&mut m.kind, MaterialKind::Plastic, "plastic");
    });
    color(ui, "albedo", &mut m.albedo, 1.0);
    let browse = super::material_texture::albedo_texture_ui(ui, m);
    if m.kind == MaterialKind::BlinnPhong {
        color(ui, "specular", &mut m.specular, 1.0);
        num(ui, "shininess", &mut m.shininess, 0.5, 0.0..=1e6);
    }
    if matches!(m.kind, MaterialKind::Metal | MaterialKind::Plastic) {
        // GGX with alpha = roughness^2; 0 is the perfect mirror (metal) or smooth coat.
        num(ui, "roughness", &mut m.roughness, 0.005, 0.0..=1.0);
    } else {
        // A roughness texture has nothing to vary on the other kinds (the builder refuses it).
        m.metallic_roughness_texture = None;
    }
    if m.kind == MaterialKind::Metal {
        // The metal's weight; the rest is a plastic coat of the same values (glTF's mix).
        let mut k = m.metallic.unwrap_or(1.0);
        num(ui, "metallic", &mut k, 0.005, 0.0..=1.0);
        m.metallic = (k < 1.0).then_some(k);
    } else {
        m.metallic = None;
    }
    if m.albedo_texture.is_some() {
        let mut cut = m.alpha_cutoff.is_some();
        ui.checkbox(&mut cut, "alpha cut-out")
            .on_hover_text("Where the albedo texture's alpha is below the cutoff, the surface is not there");
        match (cut, m.alpha_cutoff) {
            (true, None) => m.alpha_cutoff = Some(0.5),
            (false, Some(_)) => m.alpha_cutoff = None,
            _ => {}
        }
        if let Some(c) = m.alpha_cutoff.as_mut() {
            num(ui, "alpha cutoff", c, 0.005, 0.0..=1.0);
        }
    }
    // Emission makes every object with this material a light (front side only).
    let mut emissive = m.emission.is_some();
    if ui.checkbox(&mut emissive, "emissive").changed() {
        m.emission = emissive.then_some([1.0, 1.0, 1.0]);
    }
    if let Some(e) = m.emission.as_mut() {
        color(ui, "emission", e, 1e4);
    }
    num(ui, "reflectivity", &mut m.reflectivity, 0.005, 0.0..=1.0);
    num(ui, "transparency", &mut m.transparency, 0.005, 0.0..=1.0);
    // The builder requires reflectivity + transparency <= 1: keep the pair valid.
    if m.reflectivity + m.transparency > 1.0 {
        m.transparency = 1.0 - m.reflectivity;
    }
    num(ui, "ior", &mut m.ior, 0.005, 0.01..=10.0);
    ui.horizontal(|ui| {
        ui.checkbox(&mut m.fresnel, "fresnel");
        let mut two_sided = m.double_sided.unwrap_or(true);
        ui.checkbox(&mut two_sided, "double-sided")
            .on_hover_text("Off: meshes are invisible from behind (back faces culled for every ray)");
        m.double_sided = (!two_sided).then_some(false);
    });
    browse
}

/// One light's fields: kind, placement, colour and intensity.
fn light_ui(ui: &mut Ui, l: &mut LightDesc) {
    let mut kind = l.kind;
    ui.horizontal(|ui| {
        ui.label("kind");
        ui.radio_value(&mut kind, LightKind::Point, "point");
        ui.radio_value(&mut kind, LightKind::Directional, "directional");
        ui.radio_value(&mut kind, LightKind::Sphere, "sphere");
        ui.radio_value(&mut kind, LightKind::Quad, "quad");
    });
    if kind != l.kind {
        l.kind = kind;
        // A kind uses one of the two fields; the other must be absent.
        // Each kind uses its own fields; the others must be absent.
        let position = l.position.unwrap_or([0.0, 3.0, 0.0]);
        (l.position, l.direction, l.radius, l.edge_u, l.edge_v) = match kind {
            LightKind::Point => (Some(position), None, None, None, None),
            LightKind::Directional => (None, Some(l.direction.unwrap_or([-0.3, -1.0, -0.4])), None, None, None),
            LightKind::Sphere => (Some(position), None, Some(l.radius.unwrap_or(0.5)), None, None),
            LightKind::Quad => (
                Some(position),
                None,
                None,
                Some(l.edge_u.unwrap_or([1.0, 0.0, 0.0])),
                Some(l.edge_v.unwrap_or([0.0, 0.0, 1.0])),
            ),
        };
    }
    match l.kind {
        LightKind::Point | LightKind::Sphere | LightKind::Quad => {
            let mut p = l.position.unwrap_or([0.0; 3]);
            xyz(ui, "light position", &mut p, 0.02);
            l.position = Some(p);
            if l.kind == LightKind::Sphere {
                let mut r = l.radius.unwrap_or(0.0);
                num(ui, "light radius", &mut r, 0.01, 0.0..=1e4);
                l.radius = Some(r);
            }
            if l.kind == LightKind::Quad {
                let (mut u, mut v) = (l.edge_u.unwrap_or([1.0, 0.0, 0.0]), l.edge_v.unwrap_or([0.0, 0.0, 1.0]));
                xyz(ui, "edge u", &mut u, 0.01);
                xyz(ui, "edge v", &mut v, 0.01);
                // A zero-area quad is refused by the scene builder; keep the last good edges.
                if Vec3::from(u).cross(Vec3::from(v)).length() > 1e-9 {
                    (l.edge_u, l.edge_v) = (Some(u), Some(v));
                }
            }
        }
        LightKind::Directional => {
            let mut d = l.direction.unwrap_or([0.0, -1.0, 0.0]);
            xyz(ui, "light direction", &mut d, 0.01);
            if Vec3::from(d).length() > 1e-6 {
                l.direction = Some(d);
            }
        }
    }
    color(ui, "light colour", &mut l.color, 100.0);
    num(ui, "intensity", &mut l.intensity, 0.1, 0.0..=1e6);
}

/// The `[render]` settings; `background_seen` without an `[environment]`; `viewport` the
/// viewport's rectangle, for "Final resolution = viewport".
fn render_settings_ui(ui: &mut Ui, r: &mut RenderDesc, background_seen: bool, viewport: Option<Rect>) {
    ui.horizontal(|ui| {
        ui.label("integrator");
        ui.radio_value(&mut r.integrator, Integrator::Whitted, "Whitted");
        ui.radio_value(&mut r.integrator, Integrator::Path, "path");
    });
    num(ui, "width", &mut r.width, 1.0, 16..=4096);
    num(ui, "height", &mut r.height, 1.0, 16..=4096);
    num(ui, "target spp", &mut r.spp, 1.0, 1..=65536);
    num(ui, "max depth", &mut r.max_depth, 1.0, 0..=64);
    if r.integrator == Integrator::Path {
        num(ui, "roulette from bounce", &mut r.rr_depth, 1.0, 0..=64);
    }
    num(ui, "seed", &mut r.seed, 1.0, 0..=u64::MAX);
    // Adaptive sampling (docs/performance.md): stop pixels whose neighbourhood converged.
    num(
        ui,
        "adaptive threshold (0 = off)",
        &mut r.adaptive_threshold,
        0.0005,
        0.0..=1.0,
    );
    if r.adaptive_threshold > 0.0 {
        num(ui, "adaptive min spp", &mut r.adaptive_min_spp, 1.0, 1..=1024);
        num(ui, "adaptive radius", &mut r.adaptive_radius, 0.1, 0..=8);
    }
    ui.add(egui::Slider::new(&mut r.exposure_ev, -8.0..=8.0).text("exposure (EV)"));
    if background_seen {
        color(ui, "background", &mut r.background, 100.0);
    }
    ui.horizontal_wrapped(|ui| {
        ui.label("view");
        for v in crate::tracer::views::View::ALL {
            ui.radio_value(&mut r.view, v, v.name());
        }
    });
    // The final render's size from the viewport's (physical pixels), for a still framed
    // exactly as the viewport shows it.
    if let Some(rect) = viewport
        && ui.button("Final resolution = viewport").clicked()
    {
        let ppp = ui.ctx().pixels_per_point();
        r.width = ((rect.width() * ppp) as u32).clamp(16, 4096);
        r.height = ((rect.height() * ppp) as u32).clamp(16, 4096);
    }
}

/// The environment's mode and fields (`background` seeds a new constant sky); whether the sky
/// map's "Choose…" was clicked.
fn environment_fields_ui(ui: &mut Ui, env: &mut Option<EnvironmentDesc>, background: [f32; 3]) -> bool {
    let mut mode = match env {
        None => 0,
        Some(e) if e.map.is_some() => 2,
        Some(_) => 1,
    };
    let before = mode;
    ui.horizontal(|ui| {
        ui.label("environment");
        ui.radio_value(&mut mode, 0, "none");
        ui.radio_value(&mut mode, 1, "colour");
        ui.radio_value(&mut mode, 2, "map");
    });
    if mode != before {
        let (intensity, rotate_deg) = env.as_ref().map_or((1.0, 0.0), |e| (e.intensity, e.rotate_deg));
        *env = match mode {
            0 => None,
            1 => Some(EnvironmentDesc::constant(background)),
            _ => Some(EnvironmentDesc {
                color: None,
                map: Some(String::new()),
                intensity,
                rotate_deg,
            }),
        };
    }
    let Some(e) = env.as_mut() else { return false };
    let mut browse = false;
    if let Some(c) = e.color.as_mut() {
        color(ui, "sky colour", c, 1e4);
    } else if let Some(map) = e.map.as_ref() {
        ui.horizontal(|ui| {
            ui.label("sky map");
            let shown = Path::new(map)
                .file_name()
                .map_or_else(|| "none".to_string(), |n| n.to_string_lossy().into_owned());
            ui.monospace(shown).on_hover_text(map.as_str());
            browse = ui.button("Choose sky map…").clicked();
        });
    }
    num(ui, "sky intensity", &mut e.intensity, 0.01, 0.0..=1e6);
    ui.add(egui::Slider::new(&mut e.rotate_deg, -180.0..=180.0).text("sky rotation (deg)"));
    browse
}
