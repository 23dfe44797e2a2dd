//! The translate gizmo: three axis arrows (world x, y, z) drawn from the selected object or
//! light, a constant size on screen. Dragging an arrow moves the selection along its axis so
//! that the point under the mouse follows it: the new position is the point of the axis line
//! closest to the mouse's camera ray, in f64 (Ctrl snaps the move to 0.1 units). Pure
//! geometry on the built scene's camera, so the math is tested without a window; the
//! viewport maps the mouse to film positions and applies the move to the description (one
//! undo step per drag, like any edit).

use crate::scene::Camera;
use glam::{DVec3, Vec3};

/// Arrow length as a fraction of the view's height at the gizmo's depth.
const ARROW_FRACTION: f32 = 0.18;
/// How close (film pixels) the mouse must come to an arrow to grab it.
pub const GRAB_PIXELS: f32 = 7.0;
/// Ctrl-drag moves in steps of this many units.
pub const SNAP_UNITS: f64 = 0.1;

pub const AXES: [DVec3; 3] = [DVec3::X, DVec3::Y, DVec3::Z];

/// An arrow on the film: from the gizmo's centre to its tip, in film pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arrow {
    pub axis: usize,
    pub from: (f32, f32),
    pub to: (f32, f32),
}

/// The arrows of a gizmo at `centre` (the built scene's frame) seen by `cam`; an arrow whose
/// tip or centre is behind the camera is left out.
pub fn arrows(cam: &Camera, centre: Vec3) -> Vec<Arrow> {
    let depth = (centre - cam.position).dot(cam.forward);
    if depth <= 0.0 {
        return Vec::new();
    }
    let length = ARROW_FRACTION * 2.0 * depth * cam.tan_half_fov;
    let Some(from) = cam.project(centre) else {
        return Vec::new();
    };
    AXES.iter()
        .enumerate()
        .filter_map(|(axis, a)| {
            let to = cam.project(centre + a.as_vec3() * length)?;
            Some(Arrow { axis, from, to })
        })
        .collect()
}

/// The arrow under film position `p`, if one is within [`GRAB_PIXELS`] (the nearest).
pub fn grab(arrows: &[Arrow], p: (f32, f32)) -> Option<usize> {
    arrows
        .iter()
        .map(|a| (a.axis, segment_distance(p, a.from, a.to)))
        .filter(|&(_, d)| d <= GRAB_PIXELS)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(axis, _)| axis)
}

fn segment_distance(p: (f32, f32), a: (f32, f32), b: (f32, f32)) -> f32 {
    let (ab, ap) = ((b.0 - a.0, b.1 - a.1), (p.0 - a.0, p.1 - a.1));
    let len2 = ab.0 * ab.0 + ab.1 * ab.1;
    let t = if len2 > 0.0 {
        ((ap.0 * ab.0 + ap.1 * ab.1) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (dx, dy) = (ap.0 - t * ab.0, ap.1 - t * ab.1);
    (dx * dx + dy * dy).sqrt()
}

/// Where along the line `centre + s * axis` the camera ray through film position `p` passes
/// closest; None when the ray runs (nearly) parallel to the axis.
pub fn axis_parameter(cam: &Camera, centre: DVec3, axis: DVec3, p: (f32, f32)) -> Option<f64> {
    let o = cam.position.as_dvec3();
    let d = cam.direction_through(p.0, p.1).as_dvec3();
    // Closest points of two lines: minimise |centre + s axis - (o + t d)|.
    let w = centre - o;
    let (a, b, c) = (axis.dot(axis), axis.dot(d), d.dot(d));
    let (dd, e) = (axis.dot(w), d.dot(w));
    let denom = a * c - b * b;
    if denom.abs() < 1e-9 * a * c {
        return None;
    }
    Some((b * e - c * dd) / denom)
}

/// The move of a drag of `axis` from film position `start` to `now`, for a gizmo whose
/// centre was at `centre` when the drag began; `snap` rounds it to [`SNAP_UNITS`].
pub fn drag_offset(cam: &Camera, centre: DVec3, axis: usize, start: (f32, f32), now: (f32, f32), snap: bool) -> DVec3 {
    let a = AXES[axis];
    let (Some(s0), Some(s1)) = (
        axis_parameter(cam, centre, a, start),
        axis_parameter(cam, centre, a, now),
    ) else {
        return DVec3::ZERO;
    };
    let mut s = s1 - s0;
    if snap {
        s = (s / SNAP_UNITS).round() * SNAP_UNITS;
    }
    if s.is_finite() { a * s } else { DVec3::ZERO }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera::new(
            Vec3::new(0.0, 1.0, 5.0),
            Vec3::new(0.0, 0.5, 0.0),
            Vec3::Y,
            40.0,
            640,
            480,
        )
    }

    #[test]
    fn arrows_point_along_the_axes_on_screen_and_are_grabbed_near_them() {
        let cam = camera();
        let centre = Vec3::new(0.3, 0.5, 0.0);
        let a = arrows(&cam, centre);
        assert_eq!(a.len(), 3);
        // +x goes right, +y up (film y down), +z toward the camera (down on screen here).
        assert!(a[0].to.0 > a[0].from.0 + 20.0);
        assert!(a[1].to.1 < a[1].from.1 - 20.0);
        let tip = a[0].to;
        assert_eq!(grab(&a, (tip.0 - 2.0, tip.1 + 3.0)), Some(0));
        assert_eq!(grab(&a, (a[1].to.0 + 1.0, a[1].to.1)), Some(1));
        assert_eq!(grab(&a, (5.0, 5.0)), None);
        // A gizmo behind the camera has no arrows.
        assert!(arrows(&cam, Vec3::new(0.0, 1.0, 9.0)).is_empty());
    }

    #[test]
    fn a_drag_moves_the_point_under_the_mouse_along_the_axis() {
        let cam = camera();
        let centre = DVec3::new(0.3, 0.5, 0.0);
        let start = cam.project(centre.as_vec3()).expect("in view");
        // Drag to where the point 0.75 further along x projects: the move is 0.75 in x.
        let target = cam
            .project((centre + DVec3::new(0.75, 0.0, 0.0)).as_vec3())
            .expect("in view");
        let m = drag_offset(&cam, centre, 0, start, target, false);
        assert!((m - DVec3::new(0.75, 0.0, 0.0)).length() < 1e-4, "{m}");
        // Off the axis line the mouse moves the point of the axis nearest to it.
        let off = (target.0, target.1 + 30.0);
        let m2 = drag_offset(&cam, centre, 0, start, off, false);
        assert!(m2.y == 0.0 && m2.z == 0.0 && (m2.x - 0.75).abs() < 0.1, "{m2}");
        // Ctrl snaps to tenths.
        let s = drag_offset(&cam, centre, 0, start, off, true);
        assert!(((s.x / SNAP_UNITS) - (s.x / SNAP_UNITS).round()).abs() < 1e-9 && s.x != 0.0);
        // Along y.
        let up = cam
            .project((centre + DVec3::new(0.0, 0.4, 0.0)).as_vec3())
            .expect("in view");
        let m3 = drag_offset(&cam, centre, 1, start, up, false);
        assert!((m3 - DVec3::new(0.0, 0.4, 0.0)).length() < 1e-4, "{m3}");
    }

    #[test]
    fn a_ray_parallel_to_the_axis_moves_nothing() {
        let cam = camera();
        // The view direction's own line: every ray through the centre pixel runs along it.
        let centre = cam.position.as_dvec3() + cam.forward.as_dvec3() * 3.0;
        let p = cam.project(centre.as_vec3()).expect("in view");
        assert_eq!(axis_parameter(&cam, centre, cam.forward.as_dvec3(), p), None);
    }
}
