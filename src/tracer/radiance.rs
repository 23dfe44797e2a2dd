//! Radiance kept linear in each light's emission. Whitted radiance is a sum over the ray tree
//! of path weight x BRDF x geometry x `E_l`, where `E_l` (a light's colour times intensity,
//! [`Light::emission`]) enters nowhere else: no branch, cutoff or skip reads it. So the tracer
//! carries, per light, the radiance per unit emission, and a sample's value is always
//! `base + sum_l per_light[l] * E_l` in that order ([`Radiance::resolve`]). A colour or
//! intensity edit then changes a cached sample by re-resolving it, and the result has the
//! bits of a fresh render because a fresh render resolves the same parts the same way.

use crate::scene::light::Light;
use glam::Vec3;

/// Lights whose emission is factored out; later lights' contributions are added to `base`
/// already multiplied by their emission (exact as well, only not editable without re-shading).
pub const FACTORED_LIGHTS: usize = 8;

/// `base + sum_l per_light[l] * E_l`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Radiance {
    /// The background, and lights past the first [`FACTORED_LIGHTS`].
    pub base: Vec3,
    /// Per light: the radiance per unit emission, multiplied channel by channel by `E_l`.
    pub per_light: [Vec3; FACTORED_LIGHTS],
}

impl Radiance {
    pub const ZERO: Radiance = Radiance {
        base: Vec3::ZERO,
        per_light: [Vec3::ZERO; FACTORED_LIGHTS],
    };

    /// Radiance that does not depend on any light (the background, a view value).
    #[inline]
    pub fn constant(v: Vec3) -> Self {
        Self { base: v, ..Self::ZERO }
    }

    /// `self += w * other`, part by part.
    #[inline]
    pub fn add_scaled(&mut self, other: &Radiance, w: f32) {
        self.base += other.base * w;
        for (a, b) in self.per_light.iter_mut().zip(&other.per_light) {
            *a += *b * w;
        }
    }

    /// `self += w * other` with a colour weight, channel by channel.
    #[inline]
    pub fn add_scaled_rgb(&mut self, other: &Radiance, w: Vec3) {
        self.base += other.base * w;
        for (a, b) in self.per_light.iter_mut().zip(&other.per_light) {
            *a += *b * w;
        }
    }

    /// `self * w`, part by part.
    #[inline]
    pub fn scaled(mut self, w: f32) -> Self {
        self.base *= w;
        for a in &mut self.per_light {
            *a *= w;
        }
        self
    }

    /// Adds light `light`'s `unit` radiance (per unit of its `emission`).
    #[inline]
    pub fn add_light(&mut self, light: usize, unit: Vec3, emission: Vec3) {
        match self.per_light.get_mut(light) {
            Some(k) => *k += unit,
            None => self.base += unit * emission,
        }
    }

    /// The radiance under `lights`' emissions.
    #[inline]
    pub fn resolve(&self, lights: &[Light]) -> Vec3 {
        resolve_parts(self.base, &self.per_light, lights)
    }
}

/// [`Radiance::resolve`] of stored parts.
#[inline]
pub fn resolve_parts(base: Vec3, per_light: &[Vec3], lights: &[Light]) -> Vec3 {
    let mut v = base;
    for (k, light) in per_light.iter().zip(lights) {
        v += *k * light.emission();
    }
    v
}

/// A camera sample's radiance with its primary hit's diffuse albedo factored out as well: the
/// primary hit's diffuse term is `albedo * diffuse[l]` per unit of light `l`'s emission, and the
/// rest of the tree (specular, reflection, refraction) is `rest`. The value is
/// [`resolve_primary`]'s `base + sum_l (albedo * diffuse[l] + rest_l) * E_l`, so an edit of
/// the primary material's albedo re-resolves a cached sample whose tree sees that material
/// nowhere else. Factored only where that is exact: a constant albedo (no texture) and at
/// most [`FACTORED_LIGHTS`] lights; elsewhere `albedo` and `diffuse` are zero and the diffuse
/// term is in `rest`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrimaryRadiance {
    pub rest: Radiance,
    pub diffuse: [f32; FACTORED_LIGHTS],
    pub albedo: Vec3,
    /// Whether the diffuse term is factored (`albedo` is the primary material's).
    pub factored: bool,
}

impl PrimaryRadiance {
    /// A sample without a factored diffuse term.
    #[inline]
    pub fn unfactored(rest: Radiance) -> Self {
        Self {
            rest,
            diffuse: [0.0; FACTORED_LIGHTS],
            albedo: Vec3::ZERO,
            factored: false,
        }
    }

    /// The radiance under `lights`' emissions.
    #[inline]
    pub fn resolve(&self, lights: &[Light]) -> Vec3 {
        resolve_primary(self.rest.base, &self.rest.per_light, &self.diffuse, self.albedo, lights)
    }
}

/// [`PrimaryRadiance::resolve`] of stored parts: the one formula both fresh and cached camera
/// samples use (`diffuse` and `albedo` zero where nothing is factored).
#[inline]
pub fn resolve_primary(base: Vec3, rest: &[Vec3], diffuse: &[f32], albedo: Vec3, lights: &[Light]) -> Vec3 {
    let mut v = base;
    for ((k, d), light) in rest.iter().zip(diffuse).zip(lights) {
        v += (albedo * *d + *k) * light.emission();
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(e: Vec3) -> Light {
        Light::Point {
            position: Vec3::ZERO,
            intensity: e,
        }
    }

    #[test]
    fn resolve_is_linear_in_each_emission() {
        let mut r = Radiance::constant(Vec3::splat(0.1));
        r.add_light(0, Vec3::new(1.0, 2.0, 3.0), Vec3::ONE);
        r.add_light(1, Vec3::new(0.5, 0.0, 0.25), Vec3::ONE);
        let lights = [point(Vec3::new(2.0, 1.0, 0.0)), point(Vec3::splat(4.0))];
        assert_eq!(r.resolve(&lights), Vec3::new(0.1 + 2.0 + 2.0, 0.1 + 2.0, 0.1 + 1.0));
        assert_eq!(resolve_parts(r.base, &r.per_light[..2], &lights), r.resolve(&lights));
    }

    #[test]
    fn a_factored_primary_is_linear_in_its_albedo() {
        let lights = [point(Vec3::new(2.0, 1.0, 0.0)), point(Vec3::splat(4.0))];
        let mut rest = Radiance::constant(Vec3::splat(0.1));
        rest.add_light(0, Vec3::new(1.0, 0.0, 0.0), Vec3::ONE);
        let unfactored = PrimaryRadiance::unfactored(rest);
        assert_eq!(unfactored.resolve(&lights), rest.resolve(&lights));
        let mut diffuse = [0.0; FACTORED_LIGHTS];
        diffuse[..2].copy_from_slice(&[0.5, 0.25]);
        let factored = |albedo| PrimaryRadiance {
            rest,
            diffuse,
            albedo,
            factored: true,
        };
        // Light 0: (albedo * 0.5 + (1, 0, 0)) * (2, 1, 0); light 1: albedo * 0.25 * 4.
        assert_eq!(
            factored(Vec3::new(1.0, 2.0, 4.0)).resolve(&lights),
            Vec3::new(0.1 + 3.0 + 1.0, 0.1 + 1.0 + 2.0, 0.1 + 4.0)
        );
        assert_eq!(factored(Vec3::ZERO).resolve(&lights), rest.resolve(&lights));
        let stored = factored(Vec3::ONE);
        assert_eq!(
            resolve_primary(rest.base, &rest.per_light[..2], &diffuse[..2], Vec3::ONE, &lights),
            stored.resolve(&lights)
        );
    }

    #[test]
    fn lights_past_the_factored_ones_go_to_base() {
        let mut r = Radiance::ZERO;
        r.add_light(FACTORED_LIGHTS, Vec3::ONE, Vec3::new(3.0, 2.0, 1.0));
        assert_eq!(r.base, Vec3::new(3.0, 2.0, 1.0));
        assert!(r.per_light.iter().all(|k| *k == Vec3::ZERO));
        let mut s = Radiance::ZERO;
        s.add_scaled(&r, 0.5);
        assert_eq!(s.scaled(2.0), r);
    }
}
