//! Light from infinitely far away (`[environment]`): a constant radiance or a
//! latitude-longitude radiance map, importance-sampled in proportion to luminance x
//! sin(theta) for the path integrator's next-event estimation.
//!
//! The map follows Mitsuba 3's `envmap` exactly, so the two renderers agree texel for texel:
//! a local direction `d` (the world direction turned by `-rotate_deg` about +y) reads
//! `u = atan2(d.x, -d.z) / 2pi` wrapped to [0, 1) and `v = acos(d.y) / pi`; texel column `i`
//! is centred on `u = (i + 0.5) / W` (wrapping around), row `j` sits at `v = j / (H - 1)`
//! (row 0 straight up, the last row straight down), and values between are bilinear.

use crate::math::warp::{Distribution1D, UNIFORM_SPHERE_PDF, square_to_uniform_sphere};
use glam::Vec3;
use std::f32::consts::{PI, TAU};

/// A validated environment. Radiance is already scaled by `intensity`.
#[derive(Clone, Debug, PartialEq)]
pub struct Environment {
    source: Source,
    /// cos and sin of `rotate_deg`.
    rotation: (f32, f32),
}

#[derive(Clone, Debug, PartialEq)]
enum Source {
    Constant(Vec3),
    Map(RadianceMap),
}

/// A lat-long map with its sampling distribution over the cells between texel centres.
#[derive(Clone, Debug, PartialEq)]
struct RadianceMap {
    width: usize,
    height: usize,
    /// Row-major, row 0 at the top; scaled by the intensity.
    texels: Vec<Vec3>,
    /// The rows' total weights (`height - 1` cells between rows).
    rows: Distribution1D,
    /// Per cell row, the cells' weights (`width` cells, the last wrapping to column 0).
    columns: Vec<Distribution1D>,
}

/// A direction sampled toward the environment.
#[derive(Clone, Copy, Debug)]
pub struct EnvironmentSample {
    pub wi: Vec3,
    pub radiance: Vec3,
    /// Solid-angle density of `wi`.
    pub pdf: f32,
}

pub use crate::math::color::luminance;

impl Environment {
    /// A constant radiance from every direction.
    pub fn constant(radiance: Vec3) -> Self {
        Self {
            source: Source::Constant(radiance),
            rotation: (1.0, 0.0),
        }
    }

    /// A map of `width x height` linear texels (row 0 at the top), times `intensity`, turned
    /// by `rotate_deg` about +y. The caller has checked `width >= 1`, `height >= 2` and that
    /// texels are finite and non-negative.
    pub fn map(width: usize, height: usize, texels: Vec<Vec3>, intensity: f32, rotate_deg: f32) -> Self {
        let texels: Vec<Vec3> = texels.into_iter().map(|t| t * intensity).collect();
        let at = |i: usize, j: usize| texels[j * width + i % width];
        let mut row_weights = Vec::with_capacity(height - 1);
        let mut columns = Vec::with_capacity(height - 1);
        for j in 0..height - 1 {
            // Cell centre's sin(theta): the Jacobian of the lat-long parameterisation.
            let sin_theta = (PI * (j as f32 + 0.5) / (height - 1) as f32).sin();
            let cells: Vec<f32> = (0..width)
                .map(|i| {
                    // The largest corner bounds the bilinear radiance over the cell, so a
                    // cell with any light has density.
                    let corners = [at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)];
                    corners.iter().map(|&c| luminance(c)).fold(0.0f32, f32::max) * sin_theta
                })
                .collect();
            let d = Distribution1D::new(cells);
            row_weights.push(d.sum() as f32);
            columns.push(d);
        }
        let (s, c) = rotate_deg.to_radians().sin_cos();
        Self {
            source: Source::Map(RadianceMap {
                width,
                height,
                texels,
                rows: Distribution1D::new(row_weights),
                columns,
            }),
            rotation: (c, s),
        }
    }

    /// The map's direction `d` in its own frame: turned back by the rotation about +y.
    #[inline]
    fn to_local(&self, d: Vec3) -> Vec3 {
        let (c, s) = self.rotation;
        // The inverse of the right-handed rotation R_y(theta): R_y(-theta).
        Vec3::new(c * d.x - s * d.z, d.y, s * d.x + c * d.z)
    }

    #[inline]
    fn to_world(&self, d: Vec3) -> Vec3 {
        let (c, s) = self.rotation;
        Vec3::new(c * d.x + s * d.z, d.y, -s * d.x + c * d.z)
    }

    /// Radiance arriving from direction `d` (unit, pointing away from the scene).
    #[inline]
    pub fn eval(&self, d: Vec3) -> Vec3 {
        match &self.source {
            Source::Constant(c) => *c,
            Source::Map(m) => m.eval(self.to_local(d)),
        }
    }

    /// Whether next-event estimation can sample it (a black environment cannot).
    pub fn is_sampleable(&self) -> bool {
        match &self.source {
            Source::Constant(c) => c.max_element() > 0.0,
            Source::Map(m) => m.rows.is_sampleable(),
        }
    }

    /// A direction toward the environment for the point `u` in [0, 1)^2.
    #[inline]
    pub fn sample(&self, u: (f32, f32)) -> Option<EnvironmentSample> {
        match &self.source {
            Source::Constant(c) => Some(EnvironmentSample {
                wi: square_to_uniform_sphere(u),
                radiance: *c,
                pdf: UNIFORM_SPHERE_PDF,
            }),
            Source::Map(m) => {
                let (local, pdf) = m.sample(u)?;
                Some(EnvironmentSample {
                    wi: self.to_world(local),
                    radiance: m.eval(local),
                    pdf,
                })
            }
        }
    }

    /// The solid-angle density [`Self::sample`] gives direction `d`.
    #[inline]
    pub fn pdf(&self, d: Vec3) -> f32 {
        match &self.source {
            Source::Constant(_) => UNIFORM_SPHERE_PDF,
            Source::Map(m) => m.pdf(self.to_local(d)),
        }
    }

    /// Texels in the map (0 for a constant), for statistics.
    pub fn texel_count(&self) -> usize {
        match &self.source {
            Source::Constant(_) => 0,
            Source::Map(m) => m.texels.len(),
        }
    }
}

impl RadianceMap {
    /// Continuous texel coordinates of a local direction: `x` in [0, W) (column `i` at
    /// `x = i`), `y` in [0, H - 1].
    #[inline]
    fn coords(&self, d: Vec3) -> (f32, f32) {
        let u = d.x.atan2(-d.z) * (0.5 / PI);
        let v = d.y.clamp(-1.0, 1.0).acos() * (1.0 / PI);
        let w = self.width as f32;
        let mut x = u * w - 0.5;
        x -= (x / w).floor() * w;
        // Rounding can leave x == w after the wrap.
        let x = if x >= w || !x.is_finite() { 0.0 } else { x };
        let y = (v * (self.height - 1) as f32).clamp(0.0, (self.height - 1) as f32);
        (x, if y.is_finite() { y } else { 0.0 })
    }

    #[inline]
    fn texel(&self, i: usize, j: usize) -> Vec3 {
        self.texels[j * self.width + i % self.width]
    }

    #[inline]
    fn eval(&self, d: Vec3) -> Vec3 {
        let (x, y) = self.coords(d);
        let i = (x as usize).min(self.width - 1);
        let j = (y as usize).min(self.height - 2);
        let (fx, fy) = (x - i as f32, y - j as f32);
        let top = self.texel(i, j) * (1.0 - fx) + self.texel(i + 1, j) * fx;
        let bottom = self.texel(i, j + 1) * (1.0 - fx) + self.texel(i + 1, j + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// Solid-angle density per unit density over the (x, y) cells: the lat-long Jacobian.
    #[inline]
    fn jacobian(&self, sin_theta: f32) -> f32 {
        // d(omega) = sin(theta) d(theta) d(phi), theta = pi y / (H - 1), phi = 2 pi x / W.
        sin_theta * (PI / (self.height - 1) as f32) * (TAU / self.width as f32)
    }

    #[inline]
    fn sample(&self, u: (f32, f32)) -> Option<(Vec3, f32)> {
        let (j, p_row, v) = self.rows.sample(u.0)?;
        let (i, p_cell, fx) = self.columns[j].sample(u.1)?;
        let (x, y) = (i as f32 + fx, j as f32 + v);
        let theta = PI * y / (self.height - 1) as f32;
        let phi = TAU * (x + 0.5) / self.width as f32;
        let (sin_t, cos_t) = theta.sin_cos();
        if sin_t <= 1e-6 {
            return None;
        }
        let (sin_p, cos_p) = phi.sin_cos();
        let d = Vec3::new(sin_p * sin_t, cos_t, -cos_p * sin_t);
        Some((d, p_row * p_cell / self.jacobian(sin_t)))
    }

    #[inline]
    fn pdf(&self, d: Vec3) -> f32 {
        let sin_t = (d.x * d.x + d.z * d.z).sqrt();
        if sin_t <= 1e-6 {
            return 0.0;
        }
        let (x, y) = self.coords(d);
        let i = (x as usize).min(self.width - 1);
        let j = (y as usize).min(self.height - 2);
        self.rows.probability(j) * self.columns[j].probability(i) / self.jacobian(sin_t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::warp::square_to_uniform_sphere;

    fn test_map() -> Environment {
        let (w, h) = (16, 9);
        let texels = (0..w * h)
            .map(|k| {
                let (i, j) = (k % w, k / w);
                // A gradient plus one bright texel (a sun).
                let sun = if (i, j) == (11, 3) { 400.0 } else { 0.0 };
                Vec3::new(0.2 + 0.05 * i as f32, 0.5, 1.0 - 0.1 * j as f32) + Vec3::splat(sun)
            })
            .collect();
        Environment::map(w, h, texels, 1.5, 30.0)
    }

    /// The density integrates to 1 over the sphere, and the sampler's reported density is
    /// the density function at the sampled direction.
    #[test]
    fn map_density_is_normalised_and_matches_its_samples() {
        let env = test_map();
        let n = 600;
        let mut integral = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let d = square_to_uniform_sphere(((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32));
                integral += env.pdf(d) as f64 / UNIFORM_SPHERE_PDF as f64;
            }
        }
        let integral = integral / (n * n) as f64;
        assert!((integral - 1.0).abs() < 5e-3, "density integrates to {integral}");
        for k in 0..500 {
            let u = ((k as f32 * 0.618_034).fract(), (k as f32 + 0.5) / 500.0);
            if let Some(s) = env.sample(u) {
                let p = env.pdf(s.wi);
                assert!((s.pdf - p).abs() <= 2e-3 * p.max(1e-3), "{} vs {p}", s.pdf);
                assert!((s.radiance - env.eval(s.wi)).abs().max_element() < 1e-3 * s.radiance.max_element());
            }
        }
    }

    /// Mitsuba's convention: row 0 is straight up, `u = 0.5` (the middle column) is +z after
    /// no rotation, and a rotation of 90 degrees turns that column to +x.
    #[test]
    fn map_orientation_follows_mitsuba() {
        let (w, h) = (4, 3);
        let mut texels = vec![Vec3::ZERO; w * h];
        texels.iter_mut().take(w).for_each(|t| *t = Vec3::new(1.0, 0.0, 0.0)); // row 0: up
        texels
            .iter_mut()
            .skip(w)
            .take(w)
            .for_each(|t| *t = Vec3::new(0.0, 0.0, 0.1));
        // u = (i + 0.5) / 4 = 0.625 for i = 2... use columns 1 and 2 around u = 0.5.
        texels[w + 1] = Vec3::new(0.0, 2.0, 0.0);
        texels[w + 2] = Vec3::new(0.0, 2.0, 0.0);
        let env = Environment::map(w, h, texels.clone(), 1.0, 0.0);
        assert!((env.eval(Vec3::Y).x - 1.0).abs() < 1e-5);
        // atan2(0, -1) = pi: u = 0.5 is the direction +z.
        assert!((env.eval(Vec3::Z).y - 2.0).abs() < 1e-5);
        assert!(env.eval(-Vec3::Z).y < 1e-5);
        let turned = Environment::map(w, h, texels, 1.0, 90.0);
        assert!(
            (turned.eval(Vec3::X).y - 2.0).abs() < 1e-4,
            "{:?}",
            turned.eval(Vec3::X)
        );
    }

    #[test]
    fn constant_environment_samples_the_sphere_uniformly() {
        let env = Environment::constant(Vec3::splat(0.7));
        let s = env.sample((0.3, 0.9)).expect("sampleable");
        assert_eq!(s.radiance, Vec3::splat(0.7));
        assert_eq!(s.pdf, env.pdf(s.wi));
        assert!(!Environment::constant(Vec3::ZERO).is_sampleable());
    }
}
