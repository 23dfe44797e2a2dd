//! Render-ready lights.

use glam::Vec3;

/// A validated light. Radiometric quantities are already multiplied by the colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// Radiant intensity `intensity` (W/sr per channel) at `position`, 1/r^2 falloff.
    Point { position: Vec3, intensity: Vec3 },
    /// Irradiance `irradiance` (W/m^2 at normal incidence) arriving along unit `direction`
    /// (the direction the light travels).
    Directional { direction: Vec3, irradiance: Vec3 },
}

/// What a light delivers to a point: the unit direction toward the light, the irradiance at
/// normal incidence, and the distance a shadow ray must clear (infinite for directional).
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    pub wi: Vec3,
    pub irradiance: Vec3,
    pub distance: f32,
}

impl Light {
    /// The light's contribution at `p`, or None when it delivers nothing there.
    #[inline]
    pub fn sample(&self, p: Vec3) -> Option<LightSample> {
        match *self {
            Light::Point { position, intensity } => {
                let to = position - p;
                let d2 = to.length_squared();
                // A light exactly at the shaded point has no direction; it lights nothing
                // rather than producing Inf.
                if d2 <= 0.0 || !d2.is_finite() {
                    return None;
                }
                let distance = d2.sqrt();
                Some(LightSample {
                    wi: to / distance,
                    irradiance: intensity / d2,
                    distance,
                })
            }
            Light::Directional { direction, irradiance } => Some(LightSample {
                wi: -direction,
                irradiance,
                distance: f32::INFINITY,
            }),
        }
    }
}
