//! A ray: origin and direction, with the valid parametric range carried by the caller.

use glam::Vec3;

/// A ray `o + t d`. `d` is unit length for every ray the tracer spawns (shading relies on it);
/// intersection routines accept any non-zero `d`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub o: Vec3,
    pub d: Vec3,
}

impl Ray {
    pub fn new(o: Vec3, d: Vec3) -> Self {
        Self { o, d }
    }

    pub fn at(&self, t: f32) -> Vec3 {
        self.o + t * self.d
    }
}
