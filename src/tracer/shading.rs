//! Local shading models for Whitted shading. All are BRDFs in physical units, so radiance is
//! `f * E * cos(theta_i)` for irradiance `E` at normal incidence. Metal and plastic use the
//! path integrator's BSDF (`tracer::bsdf`), whose non-delta lobes are what a light shows.
//! - Lambert: `f = albedo / pi`.
//! - Blinn-Phong: `f = albedo / pi + specular * (s + 8) / (8 pi) * max(0, n . h)^s`, the
//!   energy-normalised lobe (Akenine-Moller et al., Real-Time Rendering) with the half vector
//!   `h = normalize(wo + wi)` of the paper's eq. 7.

use super::bsdf::Bsdf;
use crate::scene::Material;
use crate::scene::material::SurfacePoint;
use crate::scene_desc::MaterialKind;
use glam::Vec3;
use std::f32::consts::{FRAC_1_PI, PI};

/// The BRDF value for unit `wo`, `wi` and shading normal `n` (all on the same side), with the
/// material's constant values.
#[inline]
pub fn brdf(m: &Material, n: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
    brdf_at(m, &m.surface_at(None, None), n, wo, wi)
}

/// [`brdf`] with the surface values at the shading point (textured materials: the
/// textures' values there, from [`Material::surface_at`]).
#[inline]
pub fn brdf_at(m: &Material, s: &SurfacePoint, n: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
    let diffuse = s.albedo * FRAC_1_PI;
    match m.kind {
        MaterialKind::Lambert => diffuse,
        MaterialKind::BlinnPhong => diffuse + specular_brdf(m, n, wo, wi),
        MaterialKind::Metal | MaterialKind::Plastic => microfacet_brdf(m, s, n, wo, wi),
    }
}

/// A metal's or plastic's BRDF value (its non-delta lobes), as the path integrator's BSDF
/// evaluates it.
#[inline]
fn microfacet_brdf(m: &Material, s: &SurfacePoint, n: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
    Bsdf::new(m, s, n, n, true).local_brdf(wo, wi)
}

/// The BRDF's specular part alone (zero for Lambert): for Lambert and Blinn-Phong
/// [`brdf_with_albedo`] is `albedo / pi` plus this. Metal and plastic do not split so (their
/// albedo is not a factor of the whole); this is their whole BRDF with the constant albedo.
#[inline]
pub fn specular_brdf(m: &Material, n: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
    match m.kind {
        MaterialKind::Lambert => Vec3::ZERO,
        MaterialKind::BlinnPhong => m.specular * blinn_phong_lobe(m.shininess, n, wo, wi),
        MaterialKind::Metal | MaterialKind::Plastic => microfacet_brdf(m, &m.surface_at(None, None), n, wo, wi),
    }
}

/// The normalised Blinn-Phong lobe `(s + 8) / (8 pi) * max(0, n . h)^s`.
#[inline]
pub fn blinn_phong_lobe(shininess: f32, n: Vec3, wo: Vec3, wi: Vec3) -> f32 {
    let h = (wo + wi).normalize_or_zero();
    let nh = n.dot(h).max(0.0);
    if nh == 0.0 {
        return 0.0;
    }
    (shininess + 8.0) / (8.0 * PI) * lobe_power(nh, shininess)
}

/// `x^s` for `x` in (0, 1]. A whole exponent up to 1024 (what shininess values are in scenes)
/// is raised by squaring: a few multiplications instead of `powf`, which was 6% of a 1-spp
/// render's time, with a relative error below `s * 2^-24` (against `powf`'s ulp or so; under
/// 1e-4 for any such exponent, far below what a display shows). Other exponents use `powf`.
#[inline]
fn lobe_power(x: f32, s: f32) -> f32 {
    if !(s.fract() == 0.0 && (0.0..=1024.0).contains(&s)) {
        return x.powf(s);
    }
    let (mut n, mut base, mut acc) = (s as u32, x, 1.0f32);
    while n > 0 {
        if n & 1 == 1 {
            acc *= base;
        }
        n >>= 1;
        if n > 0 {
            base *= base;
        }
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whole exponents by squaring stay within the stated bound of the exact power (computed in
    /// f64), over the range of `n . h` and of shininess values; others are `powf`'s bits.
    #[test]
    fn lobe_power_is_within_its_bound_of_the_exact_power() {
        let mut worst = 0.0f64;
        for s in (0..=1024).step_by(7).chain([1, 2, 24, 120, 1000, 1024]) {
            for k in 1..=2000 {
                let x = 1.0 - (k as f32 / 2000.0).powi(3);
                let x = if x <= 0.0 { 1e-3 } else { x };
                let exact = (x as f64).powf(s as f64);
                let got = lobe_power(x, s as f32) as f64;
                // Results too small for f32's normal range lose relative precision in any method.
                if exact < 1e-30 {
                    assert!(got < 1e-29, "{x}^{s}: {got}");
                    continue;
                }
                let rel = (got - exact).abs() / exact;
                assert!(
                    rel <= (s as f64 + 1.0) * f32::EPSILON as f64 * 0.5,
                    "{x}^{s}: {got} vs {exact} ({rel:e})"
                );
                worst = worst.max(rel);
            }
        }
        assert!(worst > 0.0, "the test exercised rounding");
        for s in [0.5f32, 24.5, 1e4, 2000.0] {
            for x in [0.1f32, 0.5, 0.99] {
                assert_eq!(lobe_power(x, s).to_bits(), x.powf(s).to_bits(), "{x}^{s}");
            }
        }
        assert_eq!(lobe_power(0.7, 0.0), 1.0);
        assert_eq!(lobe_power(1.0, 1024.0), 1.0);
    }
}
