//! Local shading models. Both are BRDFs in physical units, so radiance is
//! `f * E * cos(theta_i)` for irradiance `E` at normal incidence.
//! - Lambert: `f = albedo / pi`.
//! - Blinn-Phong: `f = albedo / pi + specular * (s + 8) / (8 pi) * max(0, n . h)^s`, the
//!   energy-normalised lobe (Akenine-Moller et al., Real-Time Rendering) with the half vector
//!   `h = normalize(wo + wi)` of the paper's eq. 7.

use crate::scene::Material;
use crate::scene_desc::MaterialKind;
use glam::Vec3;
use std::f32::consts::{FRAC_1_PI, PI};

/// The BRDF value for unit `wo`, `wi` and shading normal `n` (all on the same side), with the
/// material's constant albedo.
#[inline]
pub fn brdf(m: &Material, n: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
    brdf_with_albedo(m, m.albedo, n, wo, wi)
}

/// [`brdf`] with the diffuse reflectance at the shading point (textured materials: the
/// texture's value there, from [`Material::albedo_at`]).
#[inline]
pub fn brdf_with_albedo(m: &Material, albedo: Vec3, n: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
    let diffuse = albedo * FRAC_1_PI;
    match m.kind {
        MaterialKind::Lambert => diffuse,
        MaterialKind::BlinnPhong => diffuse + specular_brdf(m, n, wo, wi),
    }
}

/// The BRDF's specular part alone (zero for Lambert): [`brdf_with_albedo`] is
/// `albedo / pi` plus this.
#[inline]
pub fn specular_brdf(m: &Material, n: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
    match m.kind {
        MaterialKind::Lambert => Vec3::ZERO,
        MaterialKind::BlinnPhong => m.specular * blinn_phong_lobe(m.shininess, n, wo, wi),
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
    (shininess + 8.0) / (8.0 * PI) * nh.powf(shininess)
}
