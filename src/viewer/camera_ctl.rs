//! Camera navigation on the editable description: orbit about `look_at`, pan, dolly, frame
//! a box. Pure functions of `CameraDesc`, so the viewport only maps mouse motion to them;
//! nothing here renders. The arithmetic is f64, as the description's positions are, so a
//! camera at survey coordinates moves as smoothly as one at the origin.

use crate::scene_desc::CameraDesc;
use glam::{DQuat, DVec3};

/// Radians of orbit per pixel of drag.
pub const ORBIT_RAD_PER_PX: f64 = 0.008;
/// Keep the orbit this far (radians) from the poles so `up` never becomes parallel.
const POLE_MARGIN: f64 = 0.02;

fn v(a: [f64; 3]) -> DVec3 {
    DVec3::from_array(a)
}

/// Orbits the eye about `look_at`: `dx` turns about the up axis, `dy` tilts (pixels).
pub fn orbit(cam: &mut CameraDesc, dx: f32, dy: f32) {
    let (dx, dy) = (f64::from(dx), f64::from(dy));
    let target = v(cam.look_at);
    let up = cam.up.map(f64::from);
    let up = v(up).try_normalize().unwrap_or(DVec3::Y);
    let offset = v(cam.position) - target;
    let r = offset.length();
    if r <= 0.0 || !r.is_finite() {
        return;
    }
    // Spherical coordinates about `up`: polar angle from `up`, azimuth in the plane.
    let polar = (offset.dot(up) / r).clamp(-1.0, 1.0).acos();
    let new_polar = (polar - dy * ORBIT_RAD_PER_PX).clamp(POLE_MARGIN, std::f64::consts::PI - POLE_MARGIN);
    let yaw = DQuat::from_axis_angle(up, -dx * ORBIT_RAD_PER_PX);
    let offset = yaw * offset;
    let side = up.cross(offset).try_normalize().unwrap_or(DVec3::X);
    let tilt = DQuat::from_axis_angle(side, polar - new_polar);
    let offset = tilt * offset;
    cam.position = (target + offset).to_array();
}

/// Pans eye and target together by a drag of (`dx`, `dy`) pixels in a viewport
/// `viewport_h` pixels tall, so the point at `look_at` follows the mouse.
pub fn pan(cam: &mut CameraDesc, dx: f32, dy: f32, viewport_h: f32) {
    let (dx, dy) = (f64::from(dx), f64::from(dy));
    let (pos, target) = (v(cam.position), v(cam.look_at));
    let forward = (target - pos).try_normalize().unwrap_or(DVec3::NEG_Z);
    let Some(right) = forward.cross(v(cam.up.map(f64::from))).try_normalize() else {
        return;
    };
    let up = right.cross(forward);
    let dist = (target - pos).length();
    let world_per_px = 2.0 * dist * (f64::from(cam.vfov_deg).to_radians() * 0.5).tan() / f64::from(viewport_h.max(1.0));
    let shift = (-dx * right + dy * up) * world_per_px;
    cam.position = (pos + shift).to_array();
    cam.look_at = (target + shift).to_array();
}

/// Moves the eye toward (`amount` > 0) or away from `look_at`, by a factor `exp(-amount)` of
/// the distance, never onto the target.
pub fn dolly(cam: &mut CameraDesc, amount: f32) {
    let (pos, target) = (v(cam.position), v(cam.look_at));
    let offset = pos - target;
    let new = offset * (-f64::from(amount)).exp();
    if new.length() > 1e-4 && new.is_finite() {
        cam.position = (target + new).to_array();
    }
}

/// Aims at the centre of `min..max` (scene-file coordinates) from the current direction, at
/// a distance where the bounding sphere fills the vertical field of view.
pub fn frame(cam: &mut CameraDesc, min: DVec3, max: DVec3) {
    if !(min.is_finite() && max.is_finite()) || min.cmpgt(max).any() {
        return;
    }
    let centre = (min + max) * 0.5;
    let radius = ((max - min).length() * 0.5).max(1e-3);
    let dir = (v(cam.position) - v(cam.look_at)).try_normalize().unwrap_or(DVec3::Z);
    let half = (f64::from(cam.vfov_deg).to_radians() * 0.5).clamp(0.01, 1.5);
    let dist = radius / half.sin();
    cam.look_at = centre.to_array();
    cam.position = (centre + dir * dist).to_array();
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> CameraDesc {
        CameraDesc {
            position: [0.0, 0.0, 5.0],
            look_at: [0.0; 3],
            up: [0.0, 1.0, 0.0],
            vfov_deg: 40.0,
            aperture_radius: 0.0,
            focus_distance: None,
        }
    }

    #[test]
    fn orbit_keeps_distance_and_stays_off_the_pole() {
        let mut c = cam();
        orbit(&mut c, 100.0, 0.0);
        assert!((v(c.position).length() - 5.0).abs() < 1e-4);
        assert!(c.position[0] < 0.0, "dragging right moves the eye left about +y");
        orbit(&mut c, 0.0, 10_000.0);
        let d = v(c.position).normalize();
        assert!(d.dot(DVec3::Y) < 1.0 - 1e-4);
        assert!((v(c.position).length() - 5.0).abs() < 1e-3);
    }

    #[test]
    fn pan_moves_target_with_eye_and_dolly_scales_distance() {
        let mut c = cam();
        pan(&mut c, 0.0, 100.0, 200.0);
        assert!((c.position[1] - c.look_at[1]).abs() < 1e-6);
        // 100 px of a 200 px viewport is half the view height: tan(20 deg) * 5.
        assert!((c.look_at[1] - 5.0 * 20f64.to_radians().tan()).abs() < 1e-4);
        dolly(&mut c, 2f32.ln());
        assert!(((v(c.position) - v(c.look_at)).length() - 2.5).abs() < 1e-4);
    }

    #[test]
    fn frame_fits_bounding_sphere() {
        let mut c = cam();
        frame(&mut c, DVec3::splat(9.0), DVec3::splat(11.0));
        assert_eq!(c.look_at, [10.0; 3]);
        let d = (v(c.position) - DVec3::splat(10.0)).length();
        assert!((d - 3f64.sqrt() / 20f64.to_radians().sin()).abs() < 1e-3);
    }
}
