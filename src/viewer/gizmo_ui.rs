//! The gizmos in the viewport: what the selection lets them change, a drag from grab to
//! release (one undo step, as any edit), and their drawing. The geometry is `gizmo.rs`'s.
//!
//! - Objects: translate (arrows and plane squares), rotate (rings) and scale (boxes), on world
//!   or local axes (View > Gizmo: local axes). Scale is always along the object's own axes,
//!   the only ones its `scale` can hold. A sphere's scale boxes change its radius (its scale
//!   would move a sphere placed by `center`), and it rotates only when placed by `translate`
//!   (a rotation turns `center` about the origin).
//! - Point, sphere and quad lights: translate.
//! - A directional light: its direction handle, arriving at the camera's pivot.
//! - Several objects (Shift + click, Ctrl+A): translate, at the centre of their joint box,
//!   each object moving by the same amount.
//!
//! W, E and R pick translate, rotate and scale (Blender's G, R, S are taken by other keys).

use super::app::{GlintApp, Selection};
use super::gizmo::{self, Handle, Mode};
use crate::scene_desc::{LightKind, ObjectKind, Point, Scale};
use egui::{Color32, Pos2, Rect, Stroke, Ui, Vec2};
use glam::{DVec3, Vec3};

/// What a gizmo changes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GizmoTarget {
    /// An object: its `translate`, `rotate_deg` and `scale`.
    Object(usize),
    /// An untransformed sphere's `center` (the field its inspector shows; the same move).
    SphereCentre(usize),
    /// A light's `position`.
    Light(usize),
    /// A directional light's `direction`.
    LightDirection(usize),
    /// Several selected objects, moved together (translate only).
    Group,
}

/// The value a drag started from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GizmoValue {
    Position(Point),
    Rotation([f32; 3]),
    Scale([f32; 3]),
    Radius(f32),
    Direction([f32; 3]),
}

/// Where each object of a group move started, and the move so far.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GroupMove {
    pub starts: Vec<(usize, Point, bool)>,
    pub offset: Point,
}

/// A drag in progress: the handle, where it began (film pixels), the gizmo's centre and
/// axes then (the built scene's frame) and the value as it was.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GizmoDrag {
    pub target: GizmoTarget,
    pub handle: Handle,
    pub mode: Mode,
    pub start: (f32, f32),
    pub centre: DVec3,
    pub axes: [DVec3; 3],
    pub original: GizmoValue,
}

/// An untransformed sphere's `center`: what a move edits for it (the field its inspector
/// shows; the same move as `translate`). None for every other object.
fn moves_by_centre(o: &crate::scene_desc::ObjectDesc) -> Option<Point> {
    let plain = o.kind == ObjectKind::Sphere && o.rotate_deg.is_none() && o.scale.is_none();
    o.center.filter(|_| plain)
}

const AXIS_COLORS: [Color32; 3] = [
    Color32::from_rgb(230, 70, 70),
    Color32::from_rgb(90, 210, 90),
    Color32::from_rgb(80, 130, 255),
];

impl GlintApp {
    /// What the gizmo would change for the current selection, and its centre in the built
    /// scene's frame: an object's box centre, a light's position, or for a directional light
    /// the camera's pivot.
    pub fn gizmo_target(&self) -> Option<(GizmoTarget, Vec3)> {
        let scene = self.render.scene.as_ref()?;
        if self.doc.selected_objects().len() > 1 {
            let (min, max) = self.selection_bounds()?;
            return Some((GizmoTarget::Group, (min + max) * 0.5));
        }
        match self.doc.selection {
            Selection::Object(i) if self.doc.desc().objects.get(i)?.visible != Some(false) => {
                let (min, max) = self.object_bounds(i)?;
                let target =
                    if moves_by_centre(&self.doc.desc().objects[i]).is_some() && self.gizmo_mode == Mode::Translate {
                        GizmoTarget::SphereCentre(i)
                    } else {
                        GizmoTarget::Object(i)
                    };
                Some((target, (min + max) * 0.5))
            }
            Selection::Light(i) => {
                let l = self.doc.desc().lights.get(i)?;
                if l.kind == LightKind::Directional {
                    let pivot = DVec3::from(self.doc.desc().camera.look_at) - scene.origin;
                    return Some((GizmoTarget::LightDirection(i), pivot.as_vec3()));
                }
                let p = l.position?;
                Some((GizmoTarget::Light(i), (DVec3::from(p) - scene.origin).as_vec3()))
            }
            _ => None,
        }
    }

    /// The gizmo the target shows: lights translate whatever the mode, and so does a sphere
    /// placed by `center` asked to rotate.
    fn gizmo_mode_for(&self, target: GizmoTarget) -> Mode {
        match target {
            GizmoTarget::Object(i) | GizmoTarget::SphereCentre(i) => {
                let off_centre = self
                    .doc
                    .desc()
                    .objects
                    .get(i)
                    .is_some_and(|o| o.kind == ObjectKind::Sphere && o.center.is_some_and(|c| c != [0.0; 3]));
                match self.gizmo_mode {
                    Mode::Rotate if off_centre => Mode::Translate,
                    m => m,
                }
            }
            GizmoTarget::Light(_) | GizmoTarget::LightDirection(_) | GizmoTarget::Group => Mode::Translate,
        }
    }

    fn is_sphere(&self, i: usize) -> bool {
        self.doc
            .desc()
            .objects
            .get(i)
            .is_some_and(|o| o.kind == ObjectKind::Sphere)
    }

    /// The gizmo's axes for `target` in `mode`: the object's own when local axes are on, and
    /// always for scale.
    fn gizmo_axes(&self, target: GizmoTarget, mode: Mode) -> [DVec3; 3] {
        let GizmoTarget::Object(i) = target else {
            return gizmo::AXES;
        };
        let local = self.gizmo_local || mode == Mode::Scale;
        let r = self.doc.desc().objects.get(i).and_then(|o| o.rotate_deg);
        gizmo::frame(local.then(|| Vec3::from(r.unwrap_or([0.0; 3]))))
    }

    /// The value `target` holds for a drag in `mode`.
    pub fn gizmo_value(&self, target: GizmoTarget, mode: Mode) -> Option<GizmoValue> {
        Some(match (target, mode) {
            (GizmoTarget::Object(i), Mode::Translate) => {
                GizmoValue::Position(self.doc.desc().objects.get(i)?.translate.unwrap_or([0.0; 3]))
            }
            (GizmoTarget::Object(i), Mode::Rotate) => {
                GizmoValue::Rotation(self.doc.desc().objects.get(i)?.rotate_deg.unwrap_or([0.0; 3]))
            }
            (GizmoTarget::Object(i), Mode::Scale) if self.is_sphere(i) => {
                GizmoValue::Radius(self.doc.desc().objects.get(i)?.radius?)
            }
            (GizmoTarget::Object(i), Mode::Scale) => {
                GizmoValue::Scale(self.doc.desc().objects.get(i)?.scale.map_or([1.0; 3], |s| s.as_vec()))
            }
            (GizmoTarget::SphereCentre(i), _) => GizmoValue::Position(self.doc.desc().objects.get(i)?.center?),
            (GizmoTarget::Light(i), _) => GizmoValue::Position(self.doc.desc().lights.get(i)?.position?),
            (GizmoTarget::LightDirection(i), _) => GizmoValue::Direction(self.doc.desc().lights.get(i)?.direction?),
            // The group's value is the move so far (each object keeps its own start).
            (GizmoTarget::Group, _) => GizmoValue::Position(self.gizmo_group.offset),
        })
    }

    /// Writes a value into the description (the edit a drag makes).
    pub fn set_gizmo_value(&mut self, target: GizmoTarget, v: GizmoValue) {
        match (target, v) {
            (GizmoTarget::Object(i), GizmoValue::Position(p)) => {
                self.doc.edit_object(i, |o| o.translate = Some(p));
            }
            (GizmoTarget::Object(i), GizmoValue::Rotation(r)) => {
                self.doc.edit_object(i, |o| o.rotate_deg = Some(r));
            }
            (GizmoTarget::Object(i), GizmoValue::Scale(s)) => {
                let scale = if s[0] == s[1] && s[1] == s[2] {
                    Scale::Uniform(s[0])
                } else {
                    Scale::PerAxis(s)
                };
                self.doc.edit_object(i, |o| o.scale = Some(scale));
            }
            (GizmoTarget::Object(i), GizmoValue::Radius(r)) => {
                self.doc.edit_object(i, |o| o.radius = Some(r));
            }
            (GizmoTarget::SphereCentre(i), GizmoValue::Position(p)) => {
                self.doc.edit_object(i, |o| o.center = Some(p));
            }
            (GizmoTarget::Light(i), GizmoValue::Position(p)) => {
                self.doc.edit_light(i, |l| l.position = Some(p));
            }
            (GizmoTarget::LightDirection(i), GizmoValue::Direction(d)) => {
                self.doc.edit_light(i, |l| l.direction = Some(d));
            }
            (GizmoTarget::Group, GizmoValue::Position(m)) => {
                let m = DVec3::from(m);
                for &(i, start, by_centre) in &self.gizmo_group.starts {
                    let p = Some((DVec3::from(start) + m).to_array());
                    self.doc.edit_object(i, |o| {
                        if by_centre {
                            o.center = p;
                        } else {
                            o.translate = p;
                        }
                    });
                }
                self.gizmo_group.offset = m.to_array();
            }
            _ => {}
        }
    }

    /// Starts a drag if film position `p` is on a handle of the selection's gizmo.
    pub(super) fn begin_gizmo_drag(&mut self, p: (f32, f32)) {
        let (Some((target, centre)), Some(scene)) = (self.gizmo_target(), self.render.scene.clone()) else {
            return;
        };
        let cam = scene.camera;
        let mode = self.gizmo_mode_for(target);
        let axes = self.gizmo_axes(target, mode);
        let handle = match target {
            GizmoTarget::LightDirection(i) => {
                let d = self.doc.desc().lights.get(i).and_then(|l| l.direction);
                let tail = d.and_then(|d| gizmo::direction_arrow(&cam, centre, Vec3::from(d)));
                tail.filter(|(from, _)| (from.0 - p.0).hypot(from.1 - p.1) <= gizmo::GRAB_PIXELS + 3.0)
                    .map(|_| Handle::Centre)
            }
            _ => gizmo::grab_handle(&cam, centre, &axes, mode, p),
        };
        if target == GizmoTarget::Group {
            // Each object's own start: a plain sphere moves by its centre, the rest by
            // `translate` (as each one's gizmo would).
            self.gizmo_group = GroupMove {
                starts: self
                    .doc
                    .selected_objects()
                    .into_iter()
                    .map(|i| {
                        let o = &self.doc.desc().objects[i];
                        match moves_by_centre(o) {
                            Some(c) => (i, c, true),
                            None => (i, o.translate.unwrap_or([0.0; 3]), false),
                        }
                    })
                    .collect(),
                offset: [0.0; 3],
            };
        }
        if let (Some(handle), Some(original)) = (handle, self.gizmo_value(target, mode)) {
            self.gizmo_drag = Some(GizmoDrag {
                target,
                handle,
                mode,
                start: p,
                centre: centre.as_dvec3(),
                axes,
                original,
            });
        }
    }

    /// Applies the drag in progress for the mouse at film position `p`.
    pub(super) fn update_gizmo_drag(&mut self, p: (f32, f32), snap: bool) {
        let (Some(g), Some(scene)) = (self.gizmo_drag, self.render.scene.clone()) else {
            return;
        };
        let cam = scene.camera;
        let value = match (g.original, g.handle) {
            (GizmoValue::Position(o), Handle::Axis(k)) => {
                let m = gizmo::axis_offset(&cam, g.centre, g.axes[k], g.start, p, snap);
                GizmoValue::Position((DVec3::from(o) + m).to_array())
            }
            (GizmoValue::Position(o), Handle::Plane(k)) => {
                let m = gizmo::plane_offset(&cam, g.centre, &g.axes, k, g.start, p, snap);
                GizmoValue::Position((DVec3::from(o) + m).to_array())
            }
            (GizmoValue::Rotation(r), Handle::Ring(k)) => {
                let angle = gizmo::ring_angle(&cam, g.centre, g.axes[k], g.start, p, snap);
                let turned = gizmo::rotated(Vec3::from(r).as_dvec3(), g.axes[k], angle);
                // Rounded to a millionth of a degree, so a saved file reads well.
                GizmoValue::Rotation(turned.to_array().map(|a| ((a * 1e6).round() / 1e6) as f32))
            }
            (GizmoValue::Scale(_) | GizmoValue::Radius(_), handle) => {
                let f = match handle {
                    Handle::Axis(k) => {
                        let len = gizmo::length_at(&cam, g.centre.as_vec3()).unwrap_or(1.0);
                        gizmo::axis_scale(&cam, g.centre, g.axes[k], len, g.start, p, snap) as f32
                    }
                    _ => {
                        let Some(from) = cam.project(g.centre.as_vec3()) else {
                            return;
                        };
                        let arrow = gizmo::arrows_on(&cam, g.centre.as_vec3(), &g.axes)
                            .first()
                            .map_or(40.0, |a| (a.to.0 - a.from.0).hypot(a.to.1 - a.from.1));
                        gizmo::uniform_scale(from, arrow, g.start, p, snap) as f32
                    }
                };
                match (g.original, handle) {
                    (GizmoValue::Radius(r), _) => GizmoValue::Radius(r * f),
                    (GizmoValue::Scale(s), Handle::Axis(k)) => {
                        let mut out = s;
                        out[k] = s[k] * f;
                        GizmoValue::Scale(out)
                    }
                    (GizmoValue::Scale(s), _) => GizmoValue::Scale(s.map(|c| c * f)),
                    _ => return,
                }
            }
            (GizmoValue::Direction(_), _) => match gizmo::aimed_direction(&cam, g.centre, p) {
                Some(d) => GizmoValue::Direction(d.as_vec3().to_array()),
                None => return,
            },
            _ => return,
        };
        if self.gizmo_value(g.target, g.mode) != Some(value) {
            self.set_gizmo_value(g.target, value);
        }
    }

    /// Ends the drag (with `log_ui`, says what it changed).
    pub(super) fn end_gizmo_drag(&mut self) {
        if let Some(g) = self.gizmo_drag.take()
            && self.log_ui
        {
            eprintln!(
                "glint: gizmo moved {:?} from {:?} to {:?}",
                g.target,
                g.original,
                self.gizmo_value(g.target, g.mode)
            );
        }
    }

    /// Draws the selection's gizmo (x red, y green, z blue; the grabbed or hovered handle
    /// brighter and thicker).
    pub(super) fn gizmo_ui(&self, ui: &Ui, rect: Rect, scale: f32, hover: Option<(f32, f32)>) {
        let (Some((target, centre)), Some(scene)) = (self.gizmo_target(), self.render.scene.as_ref()) else {
            return;
        };
        let cam = scene.camera;
        let painter = ui.painter_at(rect);
        let screen = |(x, y): (f32, f32)| rect.min + Vec2::new(x, y) * scale;
        let mode = self.gizmo_mode_for(target);
        let axes = self.gizmo_axes(target, mode);
        let active = match self.gizmo_drag {
            Some(g) => Some(g.handle),
            None => hover.and_then(|p| match target {
                GizmoTarget::LightDirection(_) => None,
                _ => gizmo::grab_handle(&cam, centre, &axes, mode, p),
            }),
        };
        let stroke = |h: Handle, c: Color32| {
            if active == Some(h) {
                Stroke::new(3.5, c.gamma_multiply(1.4))
            } else {
                Stroke::new(2.0, c)
            }
        };
        if let GizmoTarget::LightDirection(i) = target {
            let d = self.doc.desc().lights.get(i).and_then(|l| l.direction);
            if let Some((from, to)) = d.and_then(|d| gizmo::direction_arrow(&cam, centre, Vec3::from(d))) {
                let (a, b) = (screen(from), screen(to));
                let c = Color32::from_rgb(255, 220, 90);
                let hot = self.gizmo_drag.is_some();
                painter.arrow(a, b - a, Stroke::new(if hot { 3.5 } else { 2.5 }, c));
                painter.circle_filled(a, gizmo::BOX_PIXELS * scale, c);
            }
            return;
        }
        match mode {
            Mode::Translate => {
                for h in gizmo::plane_handles(&cam, centre, &axes) {
                    let pts: Vec<Pos2> = h.corners.iter().map(|&c| screen(c)).collect();
                    let c = AXIS_COLORS[h.normal];
                    let hot = active == Some(Handle::Plane(h.normal));
                    painter.add(egui::Shape::convex_polygon(
                        pts,
                        c.gamma_multiply(if hot { 0.7 } else { 0.35 }),
                        Stroke::new(1.0, c),
                    ));
                }
                for a in gizmo::arrows_on(&cam, centre, &axes) {
                    let (from, to) = (screen(a.from), screen(a.to));
                    painter.arrow(from, to - from, stroke(Handle::Axis(a.axis), AXIS_COLORS[a.axis]));
                }
            }
            Mode::Rotate => {
                for r in gizmo::rings(&cam, centre, &axes) {
                    let mut pts: Vec<Pos2> = r.points.iter().map(|&p| screen(p)).collect();
                    pts.push(pts[0]);
                    painter.add(egui::Shape::line(
                        pts,
                        stroke(Handle::Ring(r.axis), AXIS_COLORS[r.axis]),
                    ));
                }
            }
            Mode::Scale => {
                let side = gizmo::BOX_PIXELS * scale;
                for a in gizmo::arrows_on(&cam, centre, &axes) {
                    let (from, to) = (screen(a.from), screen(a.to));
                    let s = stroke(Handle::Axis(a.axis), AXIS_COLORS[a.axis]);
                    painter.line_segment([from, to], s);
                    painter.rect_filled(Rect::from_center_size(to, Vec2::splat(2.0 * side)), 0.0, s.color);
                }
                if let Some(c) = cam.project(centre) {
                    let s = stroke(Handle::Centre, Color32::from_gray(220));
                    painter.rect_filled(Rect::from_center_size(screen(c), Vec2::splat(2.0 * side)), 0.0, s.color);
                }
            }
        }
    }

    /// With `log_ui`, where the translate gizmo's arrows are on screen (points), once per
    /// placement.
    pub(super) fn log_gizmo(&mut self, rect: Rect, scale: f32) {
        if !self.log_ui {
            return;
        }
        let screen = |(x, y): (f32, f32)| rect.min + Vec2::new(x, y) * scale;
        let placed = match (self.gizmo_target(), self.render.scene.as_ref()) {
            (Some((target, centre)), Some(scene)) if self.gizmo_mode_for(target) == Mode::Translate => {
                let axes = self.gizmo_axes(target, Mode::Translate);
                gizmo::arrows_on(&scene.camera, centre, &axes)
                    .iter()
                    .map(|a| {
                        let (f, t) = (screen(a.from), screen(a.to));
                        (
                            f.x.round() as i32,
                            f.y.round() as i32,
                            t.x.round() as i32,
                            t.y.round() as i32,
                        )
                    })
                    .collect()
            }
            _ => Vec::new(),
        };
        if self.logged_gizmo.as_ref() != Some(&placed) {
            for (axis, a) in ["x", "y", "z"].iter().zip(&placed) {
                eprintln!("glint: gizmo {axis} arrow {},{} -> {},{}", a.0, a.1, a.2, a.3);
            }
            self.logged_gizmo = Some(placed);
        }
    }
}
