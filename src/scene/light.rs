//! Render-ready lights: point and directional (exact, one shadow ray each), and the area
//! lights behind soft shadows: a sphere (the point light is its radius-0 case) and a one-sided
//! quad, each sampled with one stratified point per camera sample so that penumbrae converge
//! with the anti-aliasing samples.
//!
//! Units: a sphere light of `intensity` I (W/sr) is a uniform emitter of radiance
//! `I / (pi R^2)`, so wherever it is fully above the horizon it delivers exactly the
//! irradiance of a point light of intensity I at its centre. A quad light of `intensity` I
//! (W/sr along its normal) is a Lambertian emitter of radiance `I / A`.

use glam::Vec3;

/// A validated light. Radiometric quantities are already multiplied by the colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// Radiant intensity `intensity` (W/sr per channel) at `position`, 1/r^2 falloff.
    Point { position: Vec3, intensity: Vec3 },
    /// Irradiance `irradiance` (W/m^2 at normal incidence) arriving along unit `direction`
    /// (the direction the light travels).
    Directional { direction: Vec3, irradiance: Vec3 },
    /// A uniformly emitting sphere: `intensity` as for a point light at `center`.
    Sphere { center: Vec3, radius: f32, intensity: Vec3 },
    /// A one-sided quad ([`QuadLight`]).
    Quad(QuadLight),
}

/// A one-sided quad `center +- edge_u / 2 +- edge_v / 2` (a parallelogram; a rectangle when
/// the edges are perpendicular), emitting toward `edge_u x edge_v` with radiant intensity
/// `intensity` along that normal. What sampling and ray tests derive from the edges alone
/// (normal, area, the edges' dual basis) is computed once here: a path tests every ray it
/// traces against each quad light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadLight {
    center: Vec3,
    edge_u: Vec3,
    edge_v: Vec3,
    pub intensity: Vec3,
    /// `edge_u x edge_v`: the emitting side, its length the area.
    normal: Vec3,
    unit_normal: Vec3,
    area: f32,
    /// The dual basis of the edges in the quad's plane: a point `center + a edge_u + b edge_v`
    /// has `a` and `b` as its dot products with these (edges need not be perpendicular).
    dual: [Vec3; 2],
}

impl QuadLight {
    /// The quad; `edge_u x edge_v` must be non-zero and finite (the scene builder checks).
    pub fn new(center: Vec3, edge_u: Vec3, edge_v: Vec3, intensity: Vec3) -> Self {
        let normal = edge_u.cross(edge_v);
        Self {
            center,
            edge_u,
            edge_v,
            intensity,
            normal,
            unit_normal: normal.normalize_or_zero(),
            area: normal.length(),
            dual: [(edge_v.cross(normal), edge_u), (normal.cross(edge_u), edge_v)].map(|(w, e)| w / e.dot(w)),
        }
    }

    /// Where `o + t d` crosses the quad in `(0, t_max)`, and whether from the front.
    #[inline]
    fn intersect(&self, o: Vec3, d: Vec3, t_max: f32) -> Option<(f32, bool)> {
        let denom = self.normal.dot(d);
        // A ray parallel to the plane (denom 0) gets an infinite or NaN t: no crossing.
        let t = self.normal.dot(self.center - o) / denom;
        if !(t > 0.0 && t < t_max) {
            return None;
        }
        let x = o + t * d - self.center;
        // Coordinates along the edges, in [-1/2, 1/2] inside.
        let (a, b) = (x.dot(self.dual[0]), x.dot(self.dual[1]));
        if a.abs() > 0.5 || b.abs() > 0.5 {
            return None;
        }
        Some((t, denom < 0.0))
    }
}

/// What a light delivers to a point: the unit direction toward the light, the irradiance at
/// normal incidence, and the distance a shadow ray must clear (infinite for directional).
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    pub wi: Vec3,
    /// `emission * scale`.
    pub irradiance: Vec3,
    /// The irradiance per unit of the light's [`Light::emission`]: everything but its colour
    /// and intensity (falloff, solid angle). The tracer keeps radiance linear in each light's
    /// emission through this, so a colour or intensity edit needs no re-trace.
    pub scale: f32,
    pub distance: f32,
    /// The solid-angle density the sample was drawn with (area lights), or infinity for a
    /// point or directional light (a delta distribution: no multiple importance sampling).
    pub pdf: f32,
}

impl LightSample {
    fn new(wi: Vec3, emission: Vec3, scale: f32, distance: f32) -> Self {
        Self {
            wi,
            irradiance: emission * scale,
            scale,
            distance,
            pdf: f32::INFINITY,
        }
    }

    fn with_pdf(self, pdf: f32) -> Self {
        Self { pdf, ..self }
    }
}

/// Where a ray meets an area light's surface (path mode: area lights are visible emitters).
#[derive(Clone, Copy, Debug)]
pub struct LightHit {
    pub t: f32,
    /// Radiance the light emits toward the ray's origin (zero from a quad's back).
    pub radiance: Vec3,
}

impl Light {
    /// The light's colour times its intensity (W/sr per channel, or W/m^2 for a directional
    /// light): the one factor of its contribution that a colour or intensity edit changes.
    #[inline]
    pub fn emission(&self) -> Vec3 {
        match *self {
            Light::Point { intensity, .. }
            | Light::Sphere { intensity, .. }
            | Light::Quad(QuadLight { intensity, .. }) => intensity,
            Light::Directional { irradiance, .. } => irradiance,
        }
    }

    /// The same light with another [`Light::emission`].
    pub fn with_emission(mut self, e: Vec3) -> Light {
        match &mut self {
            Light::Point { intensity, .. }
            | Light::Sphere { intensity, .. }
            | Light::Quad(QuadLight { intensity, .. }) => *intensity = e,
            Light::Directional { irradiance, .. } => *irradiance = e,
        }
        self
    }

    /// Whether the light has area (its samples need random numbers).
    pub fn is_area(&self) -> bool {
        matches!(self, Light::Sphere { .. } | Light::Quad(_))
    }

    /// The closest point in `(0, t_max)` where `ray` meets the light's surface (sphere and
    /// quad lights; point and directional lights have none), with the radiance it emits
    /// toward the ray's origin: `I / (pi R^2)` for a sphere, `I / A` from a quad's front.
    #[inline]
    pub fn intersect(&self, o: Vec3, d: Vec3, t_max: f32) -> Option<LightHit> {
        match *self {
            Light::Sphere {
                center,
                radius,
                intensity,
            } if radius > 0.0 => {
                let t = crate::accel::sphere::intersect_sphere(o, d, center, radius, t_max)?;
                Some(LightHit {
                    t,
                    radiance: intensity / (std::f32::consts::PI * radius * radius),
                })
            }
            Light::Quad(q) => {
                let (t, front) = q.intersect(o, d, t_max)?;
                let radiance = if front { q.intensity / q.area } else { Vec3::ZERO };
                Some(LightHit { t, radiance })
            }
            _ => None,
        }
    }

    /// The solid-angle density with which [`Self::sample`] from `p` gives direction `wi`,
    /// where the light's surface lies at distance `t` along it (area lights; 0 otherwise).
    #[inline]
    pub fn pdf(&self, p: Vec3, wi: Vec3, t: f32) -> f32 {
        match *self {
            Light::Sphere { center, radius, .. } if radius > 0.0 => {
                crate::math::warp::sphere_cone_pdf(p, center, radius)
            }
            Light::Quad(q) => {
                let cos_l = -q.unit_normal.dot(wi);
                if cos_l <= 0.0 { 0.0 } else { t * t / (q.area * cos_l) }
            }
            _ => 0.0,
        }
    }

    /// The light's contribution at `p` for the sample point `u` in [0,1)^2 (ignored by
    /// point and directional lights), or None when it delivers nothing there. For area lights
    /// `irradiance` is the one-sample estimate `L_e / pdf(wi)` (per unit projected solid
    /// angle), so `f * irradiance * cos(theta)` is an unbiased estimate of reflected radiance.
    #[inline(always)]
    pub fn sample(&self, p: Vec3, u: (f32, f32)) -> Option<LightSample> {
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
                Some(LightSample::new(to / distance, intensity, 1.0 / d2, distance))
            }
            Light::Directional { direction, irradiance } => {
                Some(LightSample::new(-direction, irradiance, 1.0, f32::INFINITY))
            }
            Light::Sphere {
                center,
                radius,
                intensity,
            } => sample_sphere(p, center, radius, intensity, u),
            Light::Quad(ref q) => sample_quad(p, q, u),
        }
    }
}

/// Uniform sampling of the cone the sphere subtends (pbrt-v4 section 6.2.3).
#[inline]
fn sample_sphere(p: Vec3, center: Vec3, radius: f32, intensity: Vec3, u: (f32, f32)) -> Option<LightSample> {
    if radius <= 0.0 {
        return Light::Point {
            position: center,
            intensity,
        }
        .sample(p, u);
    }
    // Inside or on the light it cannot be seen as a cone, and lights nothing there.
    let cone = crate::math::warp::sample_sphere_cone(p, center, radius, u)?;
    // L_e / pdf = I / (pi R^2) * 2 pi (1 - cos_max).
    let scale = 2.0 * cone.one_minus_cos_max / (radius * radius);
    Some(LightSample::new(cone.wi, intensity, scale, cone.distance).with_pdf(cone.pdf()))
}

/// Uniform area sampling of the quad, converted to solid angle.
#[inline]
fn sample_quad(p: Vec3, q: &QuadLight, u: (f32, f32)) -> Option<LightSample> {
    let x = q.center + (u.0 - 0.5) * q.edge_u + (u.1 - 0.5) * q.edge_v;
    let to = x - p;
    let d2 = to.length_squared();
    if d2 <= 0.0 || !d2.is_finite() {
        return None;
    }
    let distance = d2.sqrt();
    let wi = to / distance;
    let cos_l = -q.unit_normal.dot(wi);
    if cos_l <= 0.0 {
        return None;
    }
    // L_e * A * cos_l / d^2 with L_e = I / A.
    Some(LightSample::new(wi, q.intensity, cos_l / d2, distance).with_pdf(d2 / (q.area * cos_l)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiny_sphere_light_is_the_point_light() {
        let p = Vec3::new(0.3, -2.0, 0.1);
        let c = Vec3::new(0.0, 1.0, 0.0);
        let point = Light::Point {
            position: c,
            intensity: Vec3::splat(5.0),
        }
        .sample(p, (0.0, 0.0))
        .expect("lit");
        let sphere = Light::Sphere {
            center: c,
            radius: 1e-4,
            intensity: Vec3::splat(5.0),
        }
        .sample(p, (0.37, 0.81))
        .expect("lit");
        assert!((sphere.irradiance - point.irradiance).abs().max_element() < 1e-5 * point.irradiance.x);
        assert!((sphere.wi - point.wi).length() < 1e-4);
    }

    #[test]
    fn sphere_samples_land_on_the_sphere() {
        let c = Vec3::new(1.0, 2.0, -1.0);
        let light = Light::Sphere {
            center: c,
            radius: 0.5,
            intensity: Vec3::ONE,
        };
        for i in 0..64 {
            let u = ((i % 8) as f32 / 8.0 + 0.01, (i / 8) as f32 / 8.0 + 0.02);
            let s = light.sample(Vec3::ZERO, u).expect("lit");
            let x = s.wi * s.distance;
            assert!(((x - c).length() - 0.5).abs() < 1e-4, "sample off the sphere");
        }
        assert!(light.sample(c, (0.5, 0.5)).is_none(), "inside the light");
    }

    /// A ray toward each of the quad's own sample points (a parallelogram's: the edges are
    /// not perpendicular) meets the quad there, with `I / A` from the front and nothing from
    /// the back; rays just past its edges, parallel to it or stopped short of it miss; and
    /// the density of the hit is the sample's.
    #[test]
    fn quad_rays_find_the_quads_own_samples() {
        let (c, eu, ev) = (
            Vec3::new(0.3, 2.0, -0.4),
            Vec3::new(0.8, 0.0, 0.3),
            Vec3::new(-0.2, -0.1, 0.9),
        );
        let q = Light::Quad(QuadLight::new(c, eu, ev, Vec3::splat(6.0)));
        let area = eu.cross(ev).length();
        for (i, p) in [Vec3::new(0.1, 0.0, 0.2), Vec3::new(-1.0, -0.5, 0.7)]
            .into_iter()
            .enumerate()
        {
            for k in 0..64 {
                let u = ((k % 8) as f32 / 8.0 + 0.06, (k / 8) as f32 / 8.0 + 0.03);
                let s = q.sample(p, u).expect("lit from below");
                let h = q.intersect(p, s.wi, f32::INFINITY).expect("the ray meets the quad");
                assert!((h.t - s.distance).abs() < 1e-5 * s.distance, "point {i}, sample {k}");
                assert!((h.radiance - Vec3::splat(6.0 / area)).abs().max_element() < 1e-5);
                assert!((q.pdf(p, s.wi, h.t) - s.pdf).abs() < 1e-4 * s.pdf);
                assert!(q.intersect(p, s.wi, 0.99 * s.distance).is_none(), "stopped short");
                // From the far side, through the same point: seen from the back.
                let behind = p + s.wi * (2.0 * s.distance);
                let back = q.intersect(behind, -s.wi, f32::INFINITY).expect("the back is hit too");
                assert_eq!(back.radiance, Vec3::ZERO);
            }
        }
        let o = Vec3::new(0.0, 0.0, 0.0);
        let corner = c + 0.5 * eu + 0.5 * ev;
        let past = (corner + 0.01 * eu.normalize() - o).normalize();
        assert!(q.intersect(o, past, f32::INFINITY).is_none(), "past the edge");
        // Parallel to the plane, in it and off it.
        let off = 0.1 * eu.cross(ev).normalize();
        for start in [c - eu, c - eu + off] {
            assert!(q.intersect(start, eu.normalize(), f32::INFINITY).is_none(), "parallel");
        }
    }

    #[test]
    fn quad_is_one_sided_and_falls_off_with_cos_over_r2() {
        let q = Light::Quad(QuadLight::new(
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::new(1e-3, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 1e-3),
            Vec3::splat(8.0),
        ));
        // edge_u x edge_v = (1e-3, 0, 0) x (0, 0, 1e-3) points down (-y): it lights below.
        let s = q.sample(Vec3::ZERO, (0.5, 0.5)).expect("lit from below");
        assert!((s.irradiance.x - 8.0 / 4.0).abs() < 1e-4);
        assert!(q.sample(Vec3::new(0.0, 4.0, 0.0), (0.5, 0.5)).is_none(), "dark above");
    }
}
