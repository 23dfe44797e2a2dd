//! The transform gizmos, a constant size on screen, on world or local axes:
//! - translate: three axis arrows and three plane handles. Dragging an arrow moves the
//!   selection along its axis so that the point under the mouse follows it (the point of the
//!   axis line closest to the mouse's camera ray, in f64); a plane handle moves it in its
//!   plane (where the ray meets the plane). Ctrl snaps to 0.1 units.
//! - rotate: three rings, one about each axis; the drag turns the selection by the angle the
//!   mouse's ray sweeps in the ring's plane about the centre. Ctrl snaps to 15 degrees.
//! - scale: a box at each axis tip scales along that axis by how far the mouse's closest point
//!   on it moved relative to the arrow's length; the centre box scales uniformly by the
//!   mouse's distance from the centre on screen. Ctrl snaps to 0.1.
//! - a directional light's direction handle: an arrow arriving at the view's pivot along the
//!   light's direction; dragging its tail over a sphere about the pivot aims the light.
//!
//! Pure geometry on the built scene's camera, so the math is tested without a window; the
//! viewport maps the mouse to film positions and applies the change to the description (one
//! undo step per drag, like any edit).

use crate::scene::Camera;
use glam::{DQuat, DVec3, EulerRot, Vec3};

/// Arrow length as a fraction of the view's height at the gizmo's depth.
const ARROW_FRACTION: f32 = 0.18;
/// How close (film pixels) the mouse must come to an arrow to grab it.
pub const GRAB_PIXELS: f32 = 7.0;
/// Ctrl-drag moves in steps of this many units.
pub const SNAP_UNITS: f64 = 0.1;

pub const AXES: [DVec3; 3] = [DVec3::X, DVec3::Y, DVec3::Z];
/// Ctrl-drag rotates in steps of this many degrees.
pub const SNAP_DEGREES: f64 = 15.0;
/// Ctrl-drag scales in steps of this factor.
pub const SNAP_FACTOR: f64 = 0.1;
/// Plane handles sit between these fractions of the arrow length on their two axes.
const PLANE_HANDLE: (f32, f32) = (0.25, 0.45);
/// Points per ring drawn and grabbed.
const RING_SEGMENTS: usize = 48;
/// Half the side of a scale box, film pixels.
pub const BOX_PIXELS: f32 = 5.0;

/// Which gizmo the viewport shows (W, E, R).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Mode {
    #[default]
    Translate,
    Rotate,
    Scale,
}

/// The part of a gizmo a drag holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Handle {
    /// A translate arrow, or a scale box at its tip.
    Axis(usize),
    /// A translate plane handle: the plane normal to this axis.
    Plane(usize),
    /// A rotate ring about this axis.
    Ring(usize),
    /// The scale gizmo's centre box: uniform scale.
    Centre,
}

/// The gizmo's three axes in the world: the world's, or the object's own (its rotation).
pub fn frame(local: Option<Vec3>) -> [DVec3; 3] {
    match local {
        None => AXES,
        Some(rotate_deg) => {
            let q = rotation(rotate_deg.as_dvec3());
            AXES.map(|a| q * a)
        }
    }
}

/// The rotation `rotate_deg` stands for (x, then y, then z, about the world's axes: the order
/// the scene builder composes).
pub fn rotation(rotate_deg: DVec3) -> DQuat {
    let r = rotate_deg * (std::f64::consts::PI / 180.0);
    DQuat::from_euler(EulerRot::ZYX, r.z, r.y, r.x)
}

/// `rotate_deg` of the rotation `q`, the inverse of [`rotation`] (angles in (-180, 180]).
pub fn rotate_deg_of(q: DQuat) -> DVec3 {
    let (z, y, x) = q.normalize().to_euler(EulerRot::ZYX);
    DVec3::new(x, y, z) * (180.0 / std::f64::consts::PI)
}

/// Arrow length in world units at `centre` for `cam` (a constant size on screen).
fn arrow_length(cam: &Camera, centre: Vec3) -> Option<f32> {
    let depth = (centre - cam.position).dot(cam.forward);
    (depth > 0.0).then_some(ARROW_FRACTION * 2.0 * depth * cam.tan_half_fov)
}

/// Where the camera ray through film position `p` meets the plane through `centre` with
/// normal `n`; None when it runs along the plane or meets it behind the camera.
pub fn ray_plane(cam: &Camera, centre: DVec3, n: DVec3, p: (f32, f32)) -> Option<DVec3> {
    let o = cam.position.as_dvec3();
    let d = cam.direction_through(p.0, p.1).as_dvec3();
    let denom = d.dot(n);
    if denom.abs() < 1e-6 * n.length() {
        return None;
    }
    let t = (centre - o).dot(n) / denom;
    (t > 0.0 && t.is_finite()).then(|| o + d * t)
}

/// A translate plane handle on the film: its four corners.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneHandle {
    pub normal: usize,
    pub corners: [(f32, f32); 4],
}

/// The plane handles of a translate gizmo on axes `axes` at `centre`.
pub fn plane_handles(cam: &Camera, centre: Vec3, axes: &[DVec3; 3]) -> Vec<PlaneHandle> {
    let Some(len) = arrow_length(cam, centre) else {
        return Vec::new();
    };
    (0..3)
        .filter_map(|normal| {
            let (a, b) = (axes[(normal + 1) % 3].as_vec3(), axes[(normal + 2) % 3].as_vec3());
            let (lo, hi) = (PLANE_HANDLE.0 * len, PLANE_HANDLE.1 * len);
            let corner = |u: f32, v: f32| cam.project(centre + a * u + b * v);
            Some(PlaneHandle {
                normal,
                corners: [corner(lo, lo)?, corner(hi, lo)?, corner(hi, hi)?, corner(lo, hi)?],
            })
        })
        .collect()
}

/// A rotate ring on the film: a closed polyline.
#[derive(Clone, Debug, PartialEq)]
pub struct Ring {
    pub axis: usize,
    pub points: Vec<(f32, f32)>,
}

/// The rotate rings about `axes` at `centre`, radius one arrow length; a ring with a point
/// behind the camera is left out.
pub fn rings(cam: &Camera, centre: Vec3, axes: &[DVec3; 3]) -> Vec<Ring> {
    let Some(len) = arrow_length(cam, centre) else {
        return Vec::new();
    };
    (0..3)
        .filter_map(|axis| {
            let (a, b) = (axes[(axis + 1) % 3].as_vec3(), axes[(axis + 2) % 3].as_vec3());
            let points = (0..RING_SEGMENTS)
                .map(|k| {
                    let t = k as f32 / RING_SEGMENTS as f32 * std::f32::consts::TAU;
                    cam.project(centre + (a * t.cos() + b * t.sin()) * len)
                })
                .collect::<Option<Vec<_>>>()?;
            Some(Ring { axis, points })
        })
        .collect()
}

/// What a drag starting at film position `p` would hold, for gizmo `mode` at `centre` on
/// `axes`: the nearest handle within reach.
pub fn grab_handle(cam: &Camera, centre: Vec3, axes: &[DVec3; 3], mode: Mode, p: (f32, f32)) -> Option<Handle> {
    let arrows = arrows_on(cam, centre, axes);
    match mode {
        Mode::Translate => {
            // The plane squares first: they lie between the arrows, where an arrow's reach
            // would otherwise take the drag.
            let plane = plane_handles(cam, centre, axes)
                .into_iter()
                .find(|h| inside_quad(p, &h.corners))
                .map(|h| Handle::Plane(h.normal));
            plane.or_else(|| grab(&arrows, p).map(Handle::Axis))
        }
        Mode::Rotate => rings(cam, centre, axes)
            .iter()
            .map(|r| (r.axis, polyline_distance(p, &r.points)))
            .filter(|&(_, d)| d <= GRAB_PIXELS)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(axis, _)| Handle::Ring(axis)),
        Mode::Scale => {
            let near = |q: (f32, f32)| (p.0 - q.0).abs().max((p.1 - q.1).abs()) <= BOX_PIXELS + 2.0;
            if arrows.first().is_some_and(|a| near(a.from)) {
                return Some(Handle::Centre);
            }
            arrows.iter().find(|a| near(a.to)).map(|a| Handle::Axis(a.axis))
        }
    }
}

fn inside_quad(p: (f32, f32), q: &[(f32, f32); 4]) -> bool {
    // Inside a convex quad: the same side of every edge.
    let side = |a: (f32, f32), b: (f32, f32)| (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0);
    let s: Vec<f32> = (0..4).map(|i| side(q[i], q[(i + 1) % 4])).collect();
    s.iter().all(|&v| v >= 0.0) || s.iter().all(|&v| v <= 0.0)
}

fn polyline_distance(p: (f32, f32), points: &[(f32, f32)]) -> f32 {
    (0..points.len())
        .map(|i| segment_distance(p, points[i], points[(i + 1) % points.len()]))
        .fold(f32::INFINITY, f32::min)
}

/// An arrow on the film: from the gizmo's centre to its tip, in film pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arrow {
    pub axis: usize,
    pub from: (f32, f32),
    pub to: (f32, f32),
}

/// The arrows of a gizmo at `centre` (the built scene's frame) seen by `cam`, along the
/// world's axes; an arrow whose tip or centre is behind the camera is left out.
pub fn arrows(cam: &Camera, centre: Vec3) -> Vec<Arrow> {
    arrows_on(cam, centre, &AXES)
}

/// [`arrows`] along `axes` (the world's or the object's, see [`frame`]).
pub fn arrows_on(cam: &Camera, centre: Vec3, axes: &[DVec3; 3]) -> Vec<Arrow> {
    let Some(length) = arrow_length(cam, centre) else {
        return Vec::new();
    };
    let Some(from) = cam.project(centre) else {
        return Vec::new();
    };
    axes.iter()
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

/// The move of a drag of world `axis` from film position `start` to `now`, for a gizmo whose
/// centre was at `centre` when the drag began; `snap` rounds it to [`SNAP_UNITS`].
pub fn drag_offset(cam: &Camera, centre: DVec3, axis: usize, start: (f32, f32), now: (f32, f32), snap: bool) -> DVec3 {
    axis_offset(cam, centre, AXES[axis], start, now, snap)
}

/// [`drag_offset`] along any unit direction `a`.
pub fn axis_offset(cam: &Camera, centre: DVec3, a: DVec3, start: (f32, f32), now: (f32, f32), snap: bool) -> DVec3 {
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

/// The move of a plane-handle drag (the plane through `centre` normal to `n`): where the
/// mouse's ray meets the plane now, less where it met it at the start; `snap` rounds each
/// of the plane's two axes `a`, `b` to [`SNAP_UNITS`].
pub fn plane_offset(
    cam: &Camera,
    centre: DVec3,
    axes: &[DVec3; 3],
    normal: usize,
    start: (f32, f32),
    now: (f32, f32),
    snap: bool,
) -> DVec3 {
    let (n, a, b) = (axes[normal], axes[(normal + 1) % 3], axes[(normal + 2) % 3]);
    let (Some(p0), Some(p1)) = (ray_plane(cam, centre, n, start), ray_plane(cam, centre, n, now)) else {
        return DVec3::ZERO;
    };
    let d = p1 - p0;
    let (mut u, mut v) = (d.dot(a), d.dot(b));
    if snap {
        u = (u / SNAP_UNITS).round() * SNAP_UNITS;
        v = (v / SNAP_UNITS).round() * SNAP_UNITS;
    }
    let m = a * u + b * v;
    if m.is_finite() { m } else { DVec3::ZERO }
}

/// The angle (radians, right-handed about `axis`) a ring drag sweeps about `centre`, from
/// film position `start` to `now`; `snap` rounds it to [`SNAP_DEGREES`]. Zero when the ring
/// is seen edge-on.
pub fn ring_angle(cam: &Camera, centre: DVec3, axis: DVec3, start: (f32, f32), now: (f32, f32), snap: bool) -> f64 {
    let (Some(p0), Some(p1)) = (ray_plane(cam, centre, axis, start), ray_plane(cam, centre, axis, now)) else {
        return 0.0;
    };
    let (v0, v1) = (p0 - centre, p1 - centre);
    let mut angle = v0.cross(v1).dot(axis).atan2(v0.dot(v1));
    if snap {
        let step = SNAP_DEGREES.to_radians();
        angle = (angle / step).round() * step;
    }
    if angle.is_finite() { angle } else { 0.0 }
}

/// `rotate_deg` after turning an object of rotation `rotate_deg` by `angle` about `axis`
/// (a world direction: a local axis is its rotated image, see [`frame`]).
pub fn rotated(rotate_deg: DVec3, axis: DVec3, angle: f64) -> DVec3 {
    rotate_deg_of(DQuat::from_axis_angle(axis.normalize(), angle) * rotation(rotate_deg))
}

/// The scale factor of a drag of the scale box on `axis` (a unit world direction) from
/// `start` to `now`: one plus the move of the mouse's closest point on the axis over the
/// arrow's length (`length`, world units); at least 0.01. `snap` rounds it to [`SNAP_FACTOR`].
pub fn axis_scale(
    cam: &Camera,
    centre: DVec3,
    axis: DVec3,
    length: f64,
    start: (f32, f32),
    now: (f32, f32),
    snap: bool,
) -> f64 {
    let (Some(s0), Some(s1)) = (
        axis_parameter(cam, centre, axis, start),
        axis_parameter(cam, centre, axis, now),
    ) else {
        return 1.0;
    };
    finish_factor(1.0 + (s1 - s0) / length, snap)
}

/// The uniform scale factor of a centre-box drag: the mouse's distance from the centre on
/// the film now over its distance at the start plus one arrow (so a drag away grows and a
/// drag in shrinks smoothly, from wherever in the box it began).
pub fn uniform_scale(from: (f32, f32), arrow_pixels: f32, start: (f32, f32), now: (f32, f32), snap: bool) -> f64 {
    let dist = |p: (f32, f32)| (((p.0 - from.0).powi(2) + (p.1 - from.1).powi(2)) as f64).sqrt();
    let base = dist(start) + arrow_pixels as f64;
    finish_factor((dist(now) + arrow_pixels as f64) / base, snap)
}

fn finish_factor(f: f64, snap: bool) -> f64 {
    let f = if snap {
        (f / SNAP_FACTOR).round() * SNAP_FACTOR
    } else {
        f
    };
    if f.is_finite() { f.max(0.01) } else { 1.0 }
}

/// The gizmo length in world units at `centre` (what [`axis_scale`] divides by).
pub fn length_at(cam: &Camera, centre: Vec3) -> Option<f64> {
    arrow_length(cam, centre).map(f64::from)
}

/// A directional light's handle: an arrow from its tail to the pivot, along the light's
/// direction (light travels from tail to tip).
pub fn direction_arrow(cam: &Camera, pivot: Vec3, direction: Vec3) -> Option<((f32, f32), (f32, f32))> {
    let len = arrow_length(cam, pivot)? * 1.5;
    let d = direction.normalize_or_zero();
    if d == Vec3::ZERO {
        return None;
    }
    Some((cam.project(pivot - d * len)?, cam.project(pivot)?))
}

/// The direction a drag of the direction handle's tail to film position `now` aims the
/// light: from the point the mouse's ray meets on the sphere of the handle's length about the
/// pivot (its silhouette's nearest point when the ray misses) toward the pivot.
pub fn aimed_direction(cam: &Camera, pivot: DVec3, now: (f32, f32)) -> Option<DVec3> {
    let len = f64::from(arrow_length(cam, pivot.as_vec3())?) * 1.5;
    let o = cam.position.as_dvec3();
    let d = cam.direction_through(now.0, now.1).as_dvec3();
    let oc = o - pivot;
    let b = oc.dot(d);
    let disc = b * b - (oc.length_squared() - len * len);
    let hit = if disc >= 0.0 {
        o + d * (-b - disc.sqrt())
    } else {
        // The ray passes outside: its closest point to the pivot, pushed out to the sphere.
        let closest = o + d * (-b);
        pivot + (closest - pivot).normalize_or_zero() * len
    };
    let dir = (pivot - hit).normalize_or_zero();
    (dir != DVec3::ZERO && dir.is_finite()).then_some(dir)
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

    /// The gizmo's rotation is the one the scene builder applies for `rotate_deg`, and
    /// converting back gives the same angles.
    #[test]
    fn rotation_follows_the_builders_convention_and_round_trips() {
        for r in [
            DVec3::new(30.0, 0.0, 0.0),
            DVec3::new(0.0, -70.0, 0.0),
            DVec3::new(10.0, 20.0, 30.0),
            DVec3::new(-120.0, 45.0, 170.0),
        ] {
            let built = crate::scene::transform::Transform::from_parts(Vec3::ONE, r.as_vec3(), Vec3::ZERO);
            for v in [DVec3::X, DVec3::Y, DVec3::new(0.3, -0.5, 0.8)] {
                let want = built.world_from_object.transform_vector3(v.as_vec3()).as_dvec3();
                assert!((rotation(r) * v - want).length() < 1e-5, "{r} {v}");
            }
            let back = rotate_deg_of(rotation(r));
            assert!(
                (rotation(back) * DVec3::new(0.3, -0.5, 0.8) - rotation(r) * DVec3::new(0.3, -0.5, 0.8)).length()
                    < 1e-9
            );
        }
        // A quarter turn about world y from no rotation.
        let q = rotated(DVec3::ZERO, DVec3::Y, std::f64::consts::FRAC_PI_2);
        assert!((q - DVec3::new(0.0, 90.0, 0.0)).length() < 1e-9, "{q}");
        // Local axes are the rotation's images of the world's.
        let f = frame(Some(Vec3::new(0.0, 90.0, 0.0)));
        assert!((f[0] - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-9, "{}", f[0]);
    }

    #[test]
    fn plane_drags_follow_the_ray_in_the_plane_and_rings_measure_the_swept_angle() {
        let cam = camera();
        let centre = DVec3::new(0.3, 0.5, 0.0);
        let at = |p: DVec3| cam.project(p.as_vec3()).expect("in view");
        // The y plane (x and z): the mouse from the centre to where (0.3, 0, 0.2) further
        // projects moves the object by exactly that.
        let m = plane_offset(
            &cam,
            centre,
            &AXES,
            1,
            at(centre),
            at(centre + DVec3::new(0.3, 0.0, 0.2)),
            false,
        );
        assert!((m - DVec3::new(0.3, 0.0, 0.2)).length() < 1e-4, "{m}");
        // The z ring: from the ring's point on +x to the one 30 degrees on (toward +y).
        let len = length_at(&cam, centre.as_vec3()).expect("in front");
        let on_ring = |deg: f64| {
            let t = deg.to_radians();
            at(centre + DVec3::new(t.cos(), t.sin(), 0.0) * len)
        };
        let a = ring_angle(&cam, centre, DVec3::Z, on_ring(0.0), on_ring(30.0), false);
        assert!((a.to_degrees() - 30.0).abs() < 1e-3, "{}", a.to_degrees());
        let back = ring_angle(&cam, centre, DVec3::Z, on_ring(30.0), on_ring(-20.0), false);
        assert!((back.to_degrees() + 50.0).abs() < 1e-3);
        let snapped = ring_angle(&cam, centre, DVec3::Z, on_ring(0.0), on_ring(37.0), true);
        assert!((snapped.to_degrees() - 30.0).abs() < 1e-9, "{}", snapped.to_degrees());
        // Grabbing: the middle of a plane square, a point of a ring.
        let centre32 = centre.as_vec3();
        let sq = plane_handles(&cam, centre32, &AXES)
            .into_iter()
            .find(|h| h.normal == 2)
            .expect("the z square");
        let mid = (
            sq.corners.iter().map(|c| c.0).sum::<f32>() / 4.0,
            sq.corners.iter().map(|c| c.1).sum::<f32>() / 4.0,
        );
        assert_eq!(
            grab_handle(&cam, centre32, &AXES, Mode::Translate, mid),
            Some(Handle::Plane(2))
        );
        let r = on_ring(120.0);
        assert_eq!(
            grab_handle(&cam, centre32, &AXES, Mode::Rotate, r),
            Some(Handle::Ring(2))
        );
        assert_eq!(grab_handle(&cam, centre32, &AXES, Mode::Rotate, (1.0, 1.0)), None);
    }

    #[test]
    fn scale_boxes_scale_by_the_moved_fraction_and_the_direction_handle_aims_back() {
        let cam = camera();
        let centre = DVec3::new(0.3, 0.5, 0.0);
        let len = length_at(&cam, centre.as_vec3()).expect("in front");
        let at = |p: DVec3| cam.project(p.as_vec3()).expect("in view");
        // The x box from its tip to 1.5 arrow lengths out: 1.5 times wider.
        let f = axis_scale(
            &cam,
            centre,
            DVec3::X,
            len,
            at(centre + DVec3::X * len),
            at(centre + DVec3::X * 1.5 * len),
            false,
        );
        assert!((f - 1.5).abs() < 1e-4, "{f}");
        let snapped = axis_scale(
            &cam,
            centre,
            DVec3::X,
            len,
            at(centre + DVec3::X * len),
            at(centre + DVec3::X * 1.46 * len),
            true,
        );
        assert!((snapped - 1.5).abs() < 1e-9, "{snapped}");
        // Never through zero.
        let tiny = axis_scale(
            &cam,
            centre,
            DVec3::X,
            len,
            at(centre + DVec3::X * len),
            at(centre - DVec3::X * 3.0 * len),
            false,
        );
        assert_eq!(tiny, 0.01);
        // Uniform: from the centre's box out by one arrow on screen doubles.
        assert!((uniform_scale((100.0, 100.0), 50.0, (100.0, 100.0), (150.0, 100.0), false) - 2.0).abs() < 1e-9);
        let centre32 = centre.as_vec3();
        let tip = arrows(&cam, centre32)[1].to;
        assert_eq!(
            grab_handle(&cam, centre32, &AXES, Mode::Scale, tip),
            Some(Handle::Axis(1))
        );
        assert_eq!(
            grab_handle(&cam, centre32, &AXES, Mode::Scale, at(centre)),
            Some(Handle::Centre)
        );
        // Dragging the direction handle's tail to where it is aims the light as it was.
        let d = Vec3::new(-0.4, -1.0, -0.6).normalize();
        let (tail, head) = direction_arrow(&cam, centre32, d).expect("in view");
        assert_eq!(head, at(centre));
        let aimed = aimed_direction(&cam, centre, tail).expect("on the sphere");
        assert!((aimed - d.as_dvec3()).length() < 1e-3, "{aimed} vs {d}");
    }
}
