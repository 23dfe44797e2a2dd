//! The viewer's ray-tree inspector: in inspect mode (or with Alt+click) a click traces the
//! pixel's camera sample again through `tracer::inspect` against the scene on screen, a panel
//! shows the tree (one collapsible header per ray, its terms in a grid), and the rays are
//! drawn over the viewport. One pixel is microseconds of tracing, so it runs on the UI thread.
//! Display only: nothing here edits the scene or restarts a render.

use super::app::GlintApp;
use crate::scene::Scene;
use crate::tracer::Skips;
use crate::tracer::inspect::{RayNode, RayTree, SceneNames, inspect_pixel};
use crate::tracer::integrator::RayKind;
use egui::{Color32, Rect, Shape, Stroke, Ui, Vec2};
use glam::Vec3;
use std::sync::Arc;

pub const PRIMARY_COLOR: Color32 = Color32::from_rgb(255, 255, 255);
pub const REFLECTION_COLOR: Color32 = Color32::from_rgb(80, 200, 255);
pub const REFRACTION_COLOR: Color32 = Color32::from_rgb(90, 255, 120);
pub const SHADOW_COLOR: Color32 = Color32::from_rgb(255, 220, 60);
/// Path-mode bounces (sampled from the whole BSDF): violet.
pub const BOUNCE_COLOR: Color32 = Color32::from_rgb(190, 120, 255);
pub const BLOCKED_COLOR: Color32 = Color32::from_rgb(255, 60, 60);

/// The inspector's state (display only, not saved with the scene).
#[derive(Default)]
pub struct RayTreeState {
    /// Clicks in the viewport inspect instead of selecting.
    pub inspect_mode: bool,
    /// Draw the tree's rays over the viewport.
    pub show_rays: bool,
    /// The inspected pixel and camera sample.
    pub pixel: Option<(u32, u32)>,
    pub sample: u32,
    pub tree: Option<RayTree>,
    pub error: Option<String>,
    /// The scene the tree was traced in: a rebuilt scene (an edit) traces the pixel again.
    traced_in: Option<Arc<Scene>>,
}

impl RayTreeState {
    pub fn new() -> Self {
        Self {
            show_rays: true,
            ..Default::default()
        }
    }
}

/// The colour a ray is drawn in.
pub fn ray_color(kind: RayKind, blocked: bool) -> Color32 {
    match kind {
        RayKind::Primary => PRIMARY_COLOR,
        RayKind::Reflection => REFLECTION_COLOR,
        RayKind::Refraction => REFRACTION_COLOR,
        RayKind::Shadow if blocked => BLOCKED_COLOR,
        RayKind::Shadow => SHADOW_COLOR,
        RayKind::Bounce => BOUNCE_COLOR,
    }
}

/// The part of segment `a`-`b` in front of the camera plane (`near` along `forward` from
/// `eye`), so a ray starting at or behind the eye still projects.
pub fn clip_to_front(a: Vec3, b: Vec3, eye: Vec3, forward: Vec3, near: f32) -> Option<(Vec3, Vec3)> {
    let (za, zb) = ((a - eye).dot(forward), (b - eye).dot(forward));
    if za < near && zb < near {
        return None;
    }
    let cut = |p: Vec3, q: Vec3, zp: f32, zq: f32| p + (q - p) * ((near - zp) / (zq - zp));
    Some(match (za >= near, zb >= near) {
        (true, true) => (a, b),
        (false, _) => (cut(a, b, za, zb), b),
        (_, false) => (a, cut(b, a, zb, za)),
    })
}

impl GlintApp {
    /// Where the viewport image was drawn last frame (screen points), for tests that click it.
    pub fn viewport_rect(&self) -> Option<Rect> {
        self.viewport_rect
    }

    /// Traces the pixel under film position (`fx`, `fy`) into the ray-tree panel.
    pub fn inspect_at(&mut self, fx: f32, fy: f32) {
        if fx < 0.0 || fy < 0.0 {
            return;
        }
        self.ray_tree.pixel = Some((fx as u32, fy as u32));
        self.trace_ray_tree();
    }

    /// (Re)traces the inspected pixel in the current scene.
    pub fn trace_ray_tree(&mut self) {
        let (Some(scene), Some((x, y))) = (self.render.scene.clone(), self.ray_tree.pixel) else {
            return;
        };
        let names = SceneNames::from_desc(self.doc.desc());
        let st = &mut self.ray_tree;
        match inspect_pixel(&scene, &names, x, y, st.sample, Skips::default()) {
            Ok(t) => {
                st.tree = Some(t);
                st.error = None;
            }
            Err(e) => {
                st.tree = None;
                st.error = Some(e.to_string());
            }
        }
        st.traced_in = Some(scene);
    }

    /// The panel: the mode switch, the pixel and sample, and the tree.
    pub(super) fn ray_tree_ui(&mut self, ui: &mut Ui) {
        let stale = match (&self.ray_tree.traced_in, &self.render.scene) {
            (Some(a), Some(b)) => !Arc::ptr_eq(a, b),
            _ => false,
        };
        if stale {
            self.trace_ray_tree();
        }
        let st = &mut self.ray_tree;
        ui.checkbox(&mut st.inspect_mode, "inspect mode")
            .on_hover_text("Click a pixel to see its ray tree (Alt+click works in any mode)");
        ui.checkbox(&mut st.show_rays, "draw rays");
        let mut retrace = false;
        ui.horizontal(|ui| {
            let l = ui.label("sample");
            retrace |= ui
                .add(egui::DragValue::new(&mut st.sample).range(0..=65535))
                .labelled_by(l.id)
                .changed();
            if let Some(t) = &st.tree
                && ui
                    .button("Copy as text")
                    .on_hover_text("The tree as `glint inspect` prints it")
                    .clicked()
            {
                ui.ctx().copy_text(t.to_text());
            }
            if st.tree.is_some() && ui.button("Clear").clicked() {
                st.tree = None;
                st.pixel = None;
            }
        });
        if retrace {
            self.trace_ray_tree();
        }
        let st = &self.ray_tree;
        if let Some(e) = &st.error {
            ui.colored_label(Color32::from_rgb(255, 110, 110), e);
        }
        let Some(tree) = &st.tree else {
            ui.weak("No pixel inspected: turn on inspect mode and click the image, or Alt+click.");
            return;
        };
        legend_ui(ui);
        let r = &tree.rays;
        ui.label(format!(
            "pixel ({}, {}) sample {}: {} rays ({} primary, {} shadow, {} reflection, {} refraction)",
            tree.pixel[0],
            tree.pixel[1],
            tree.sample,
            r.total(),
            r.primary,
            r.shadow,
            r.reflection,
            r.refraction
        ));
        ui.label(format!("radiance {}", rgb(tree.radiance)));
        if let Some(s) = &self.render.scene
            && s.settings.view != crate::scene_desc::View::Shaded
        {
            ui.weak(format!(
                "The image shows the {} view; the tree is the shaded radiance.",
                s.settings.view.name()
            ));
        }
        // Scrolls sideways rather than widening the panel (and shrinking the viewport).
        egui::ScrollArea::horizontal()
            .id_salt("glint-ray-tree-scroll")
            .show(ui, |ui| node_ui(ui, &tree.root, "root"));
    }

    /// Draws the inspected tree's rays over the viewport image at `rect` (`scale` screen
    /// points per pixel).
    pub(super) fn ray_tree_overlay_ui(&self, ui: &Ui, rect: Rect, scale: f32) {
        if self.ray_tree.inspect_mode && ui.rect_contains_pointer(rect) {
            ui.ctx().set_cursor_icon(egui::CursorIcon::Crosshair);
        }
        let (Some(tree), Some(scene)) = (&self.ray_tree.tree, &self.render.scene) else {
            return;
        };
        if !self.ray_tree.show_rays {
            return;
        }
        let cam = scene.camera;
        let near = 1e-3 * (cam.focus_distance.max(1e-3));
        let to_screen = |p: Vec3| cam.project(p).map(|(x, y)| rect.min + Vec2::new(x, y) * scale);
        let painter = ui.painter_at(rect);
        for s in tree.segments() {
            let color = ray_color(s.kind, s.blocked);
            let stroke = Stroke::new(if s.kind == RayKind::Shadow { 1.5 } else { 2.0 }, color);
            let Some((a, b)) = clip_to_front(s.from, s.to, cam.position, cam.forward, near) else {
                continue;
            };
            let (Some(pa), Some(pb)) = (to_screen(a), to_screen(b)) else {
                continue;
            };
            if s.blocked {
                painter.extend(Shape::dashed_line(&[pa, pb], stroke, 6.0, 4.0));
            } else {
                painter.line_segment([pa, pb], stroke);
            }
            if s.kind != RayKind::Shadow {
                painter.circle_filled(pb, 3.0, color);
            }
        }
        // The pixel itself.
        let p = rect.min + Vec2::new(tree.pixel[0] as f32 + 0.5, tree.pixel[1] as f32 + 0.5) * scale;
        let stroke = Stroke::new(1.5, PRIMARY_COLOR);
        painter.circle_stroke(p, 6.0, stroke);
        painter.line_segment([p - Vec2::X * 10.0, p - Vec2::X * 4.0], stroke);
        painter.line_segment([p + Vec2::X * 4.0, p + Vec2::X * 10.0], stroke);
        painter.line_segment([p - Vec2::Y * 10.0, p - Vec2::Y * 4.0], stroke);
        painter.line_segment([p + Vec2::Y * 4.0, p + Vec2::Y * 10.0], stroke);
    }
}

fn rgb(v: [f32; 3]) -> String {
    format!("({:.4}, {:.4}, {:.4})", v[0], v[1], v[2])
}

fn legend_ui(ui: &mut Ui) {
    ui.horizontal_wrapped(|ui| {
        for (name, c) in [
            ("primary", PRIMARY_COLOR),
            ("reflection", REFLECTION_COLOR),
            ("refraction", REFRACTION_COLOR),
            ("shadow", SHADOW_COLOR),
            ("blocked (dashed)", BLOCKED_COLOR),
        ] {
            // Swatch and name wrap together.
            ui.horizontal(|ui| {
                let (r, _) = ui.allocate_exact_size(egui::vec2(12.0, 12.0), egui::Sense::hover());
                ui.painter().rect_filled(r, 2.0, c);
                ui.label(name);
            });
        }
    });
}

/// A header line: the ray, where it went, what it gives the pixel.
pub fn short_title(n: &RayNode) -> String {
    let gives = rgb(n.contribution);
    if let Some(s) = &n.shadow {
        let state = match (&s.blocker, s.traced, s.blocked) {
            (_, false, _) => "behind the surface".to_string(),
            (Some(b), _, true) => format!("blocked by {}", b.object_name),
            (None, _, true) => "blocked".to_string(),
            _ => "lit".to_string(),
        };
        return format!("shadow -> {}: {state}, gives {gives}", s.light_name);
    }
    let target = match &n.hit {
        Some(h) => h.object_name.clone(),
        None => "background".to_string(),
    };
    format!("{} (depth {}) -> {target}, gives {gives}", n.branch.name(), n.depth)
}

/// One ray: a header in its colour, the terms in a grid, then its children.
fn node_ui(ui: &mut Ui, n: &RayNode, path: &str) {
    let blocked = n.shadow.as_ref().is_some_and(|s| s.blocked);
    let title = egui::RichText::new(short_title(n)).color(ray_color(n.kind, blocked));
    egui::CollapsingHeader::new(title)
        .id_salt(path)
        .default_open(n.kind != RayKind::Shadow && n.depth < 2)
        .show(ui, |ui| {
            egui::Grid::new(format!("{path}-grid"))
                .num_columns(2)
                .striped(true)
                .show(ui, |ui| {
                    let mut row = |k: &str, v: String| {
                        ui.label(k);
                        ui.label(v);
                        ui.end_row();
                    };
                    row("origin", rgb(n.origin));
                    row("direction", rgb(n.direction));
                    row("throughput", rgb(n.throughput));
                    row("factor / path weight", format!("{:.4} / {:.4}", n.factor, n.weight));
                    row("radiance", rgb(n.radiance));
                    row("contribution", rgb(n.contribution));
                    if let Some(b) = n.background {
                        row("miss", format!("background {}", rgb(b)));
                    }
                    if let Some(h) = &n.hit {
                        row("object", format!("{} (object {})", h.object_name, h.object));
                        row("material", h.material.clone());
                        row("primitive", format!("{} {}", h.primitive, h.primitive_index));
                        row("distance", format!("{:.4}", h.distance));
                        row("point", rgb(h.point));
                        row("shading normal", rgb(h.shading_normal));
                        row("geometric normal", rgb(h.geometric_normal));
                        row("side", if h.front_face { "front" } else { "back" }.into());
                    }
                    if let Some(m) = &n.material {
                        row(
                            "material weights",
                            format!(
                                "local {:.3}, mirror {:.3}, dielectric {:.3} (ior {:.3})",
                                m.local_weight, m.reflectivity, m.transparency, m.ior
                            ),
                        );
                        row("albedo", rgb(m.albedo));
                    }
                    if let Some(t) = &n.terms {
                        row("diffuse", rgb(t.diffuse));
                        row("specular", rgb(t.specular));
                        row("local", rgb(t.local));
                        row("mirror", rgb(t.mirror));
                        row("dielectric reflected", rgb(t.dielectric_reflected));
                        row("refracted", rgb(t.refracted));
                    }
                    if let Some(d) = &n.dielectric {
                        row(
                            "Fresnel F / 1 - F",
                            format!("{:.4} / {:.4}", d.fresnel, d.transmittance),
                        );
                        row(
                            "eta, cos_i, 1/eta^2",
                            format!(
                                "{:.4}, {:.4}, {:.4}{}",
                                d.eta,
                                d.cos_i,
                                d.eta2_factor,
                                if d.total_internal_reflection { " (TIR)" } else { "" }
                            ),
                        );
                    }
                    if let Some(s) = &n.shadow {
                        row(
                            "light",
                            format!("{} \"{}\" (light {})", s.light_kind, s.light_name, s.light),
                        );
                        if let Some(p) = s.light_point {
                            row("light point", rgb(p));
                        }
                        row("cos theta", format!("{:.4}", s.cos_theta));
                        row("irradiance", rgb(s.irradiance));
                        row("diffuse", rgb(s.diffuse));
                        row("specular", rgb(s.specular));
                        if let Some(b) = &s.blocker {
                            let by = format!("{} (object {}), t = {:.4}", b.object_name, b.object, b.distance);
                            row("blocked by", by);
                            row("blocker point", rgb(b.point));
                        }
                    }
                    for note in &n.notes {
                        row("note", note.clone());
                    }
                });
            for (i, c) in n.children.iter().enumerate() {
                node_ui(ui, c, &format!("{path}/{i}"));
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_keeps_the_part_in_front_of_the_camera() {
        let (eye, fwd) = (Vec3::ZERO, Vec3::NEG_Z);
        let (a, b) = (Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.0, 0.0, -3.0));
        let (p, q) = clip_to_front(a, b, eye, fwd, 0.1).expect("partly in front");
        assert!((p - Vec3::new(0.0, 0.0, -0.1)).length() < 1e-6 && q == b);
        let (p, q) = clip_to_front(b, a, eye, fwd, 0.1).expect("partly in front");
        assert!(p == b && (q - Vec3::new(0.0, 0.0, -0.1)).length() < 1e-6);
        assert!(clip_to_front(a, a * 2.0, eye, fwd, 0.1).is_none());
        assert_eq!(clip_to_front(b, b * 2.0, eye, fwd, 0.1), Some((b, b * 2.0)));
    }

    #[test]
    fn blocked_shadow_rays_have_their_own_colour() {
        assert_ne!(ray_color(RayKind::Shadow, true), ray_color(RayKind::Shadow, false));
        let all = [
            ray_color(RayKind::Primary, false),
            ray_color(RayKind::Reflection, false),
            ray_color(RayKind::Refraction, false),
            ray_color(RayKind::Shadow, false),
            ray_color(RayKind::Shadow, true),
            ray_color(RayKind::Bounce, false),
        ];
        for i in 0..all.len() {
            for j in i + 1..all.len() {
                assert_ne!(all[i], all[j]);
            }
        }
    }
}
