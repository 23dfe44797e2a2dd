//! The camera: pinhole perspective (or thin lens when the aperture is non-zero).

use crate::math::Ray;
use glam::Vec3;

/// A validated camera for an image of `width x height` pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    pub vfov_deg: f32,
    /// tan(vfov / 2).
    pub tan_half_fov: f32,
    pub width: u32,
    pub height: u32,
    /// Thin-lens aperture radius (0 = pinhole).
    pub aperture_radius: f32,
    /// Distance to the plane in focus.
    pub focus_distance: f32,
}

impl Camera {
    /// `forward` and `up_hint` must be non-parallel and non-zero (checked by the scene builder).
    pub fn new(position: Vec3, look_at: Vec3, up_hint: Vec3, vfov_deg: f32, width: u32, height: u32) -> Self {
        let forward = (look_at - position).normalize();
        let right = forward.cross(up_hint).normalize();
        let up = right.cross(forward);
        Self {
            position,
            forward,
            right,
            up,
            vfov_deg,
            tan_half_fov: (vfov_deg.to_radians() * 0.5).tan(),
            width,
            height,
            aperture_radius: 0.0,
            focus_distance: (look_at - position).length(),
        }
    }

    /// The same camera for another resolution.
    pub fn with_resolution(mut self, width: u32, height: u32) -> Self {
        self.width = width;
        self.height = height;
        self
    }

    /// The direction through film position (fx, fy) in pixels, (0,0) the top-left corner.
    #[inline]
    pub fn direction_through(&self, fx: f32, fy: f32) -> Vec3 {
        let aspect = self.width as f32 / self.height as f32;
        let sx = (2.0 * fx / self.width as f32 - 1.0) * self.tan_half_fov * aspect;
        let sy = (1.0 - 2.0 * fy / self.height as f32) * self.tan_half_fov;
        (self.forward + sx * self.right + sy * self.up).normalize()
    }

    /// The primary ray through film position (fx, fy); `lens` in [0,1)^2 picks the point on
    /// the aperture (ignored for a pinhole).
    #[inline(always)]
    pub fn generate_ray(&self, fx: f32, fy: f32, lens: (f32, f32)) -> Ray {
        let d = self.direction_through(fx, fy);
        if self.aperture_radius <= 0.0 {
            return Ray::new(self.position, d);
        }
        // Thin lens: all rays through the film point meet on the focal plane at distance
        // focus_distance along the optical axis.
        let focus = self.position + d * (self.focus_distance / d.dot(self.forward));
        let (r, phi) = (lens.0.sqrt() * self.aperture_radius, lens.1 * std::f32::consts::TAU);
        let o = self.position + r * (phi.cos() * self.right + phi.sin() * self.up);
        Ray::new(o, (focus - o).normalize())
    }

    /// The film position (in pixels) a world point projects to, if it is in front.
    pub fn project(&self, p: Vec3) -> Option<(f32, f32)> {
        let v = p - self.position;
        let z = v.dot(self.forward);
        if z <= 0.0 {
            return None;
        }
        let aspect = self.width as f32 / self.height as f32;
        let sx = v.dot(self.right) / z / (self.tan_half_fov * aspect);
        let sy = v.dot(self.up) / z / self.tan_half_fov;
        Some((
            (sx + 1.0) * 0.5 * self.width as f32,
            (1.0 - sy) * 0.5 * self.height as f32,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_pixel_looks_forward_and_corners_are_right_handed() {
        let c = Camera::new(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 90.0, 200, 100);
        assert!((c.direction_through(100.0, 50.0) - Vec3::NEG_Z).length() < 1e-6);
        // Top-left of the film points up and to the left (-x).
        let tl = c.direction_through(0.0, 0.0);
        assert!(tl.x < 0.0 && tl.y > 0.0);
        let p = Vec3::new(0.3, -0.2, 1.0);
        let (fx, fy) = c.project(p).expect("in front");
        let d = c.direction_through(fx, fy);
        assert!((d - (p - c.position).normalize()).length() < 1e-5);
    }
}
