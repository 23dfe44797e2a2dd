//! Specular optics: the reflection law, Snell's law and the exact dielectric Fresnel
//! reflectance (unpolarised). Directions point away from the surface (pbrt convention), and
//! `n` lies in `wo`'s hemisphere.
//!
//! The paper's refraction formula (its eq. 9) takes a square root that goes negative past the
//! critical angle; here total internal reflection is detected first and reported as `None`.

use glam::Vec3;

/// Mirror direction of `wo` about `n`: `2 (n . wo) n - wo` (the paper's eq. 8).
#[inline]
pub fn reflect(wo: Vec3, n: Vec3) -> Vec3 {
    2.0 * n.dot(wo) * n - wo
}

/// The transmitted direction for a ray arriving along `-wo` (so `wo` points back toward where
/// it came from), through an interface with relative index `eta = n_transmitted /
/// n_incident`. None on total internal reflection.
#[inline]
pub fn refract(wo: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = n.dot(wo).clamp(0.0, 1.0);
    let cos_t = transmitted_cos(cos_i, eta)?;
    Some(refracted(wo, n, eta, cos_i, cos_t))
}

/// [`refract`]'s direction from the incidence and transmitted cosines (`cos_i` clamped to
/// [0, 1], `cos_t` from [`snell_fresnel`]).
#[inline]
pub fn refracted(wo: Vec3, n: Vec3, eta: f32, cos_i: f32, cos_t: f32) -> Vec3 {
    (-wo / eta + (cos_i / eta - cos_t) * n).normalize()
}

/// The cosine of the transmitted angle, or None on total internal reflection. Evaluated in
/// f64: in f32, `1 - cos_i^2` rounds to 1 within ~2e-4 rad of grazing (reporting TIR at
/// eta = 1) and `1 - sin_t^2` loses every digit near the critical angle, where Fresnel
/// reflectance is steepest (the stress suite measured R + T off by 0.03 there).
#[inline]
fn transmitted_cos(cos_i: f32, eta: f32) -> Option<f32> {
    transmitted_cos_f64(cos_i as f64, eta as f64).map(|c| c as f32)
}

/// [`transmitted_cos`] in f64, for an incidence cosine in [0, 1].
#[inline]
fn transmitted_cos_f64(c: f64, eta: f64) -> Option<f64> {
    let sin2_t = (1.0 - c) * (1.0 + c) / (eta * eta);
    if sin2_t >= 1.0 {
        return None;
    }
    Some((1.0 - sin2_t).sqrt())
}

/// Exact Fresnel reflectance of a smooth dielectric for incidence cosine `cos_i` (>= 0) and
/// relative index `eta = n_t / n_i`. Returns 1 under total internal reflection. Computed in
/// f64 for the reason given at `transmitted_cos`.
#[inline]
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    snell_fresnel(cos_i, eta).map_or(1.0, |(_, f)| f)
}

/// Snell's law and the Fresnel reflectance at once, sharing their square root: the
/// transmitted cosine (None under total internal reflection) and the reflectance, the very
/// values [`refract`] and [`fresnel_dielectric`] compute for `cos_i` (clamped to [0, 1]).
#[inline]
pub fn snell_fresnel(cos_i: f32, eta: f32) -> Option<(f32, f32)> {
    let c = cos_i.clamp(0.0, 1.0) as f64;
    let eta = eta as f64;
    let cos_t = transmitted_cos_f64(c, eta)?;
    let r_parl = (eta * c - cos_t) / (eta * c + cos_t);
    let r_perp = (c - eta * cos_t) / (c + eta * cos_t);
    Some((cos_t as f32, (0.5 * (r_parl * r_parl + r_perp * r_perp)) as f32))
}

/// The hemispherical average of the dielectric Fresnel reflectance for relative index `eta`
/// (the fraction of diffuse light an interface reflects), by the fits Mitsuba 3 uses: Egan
/// and Hilgeman (1973) for `eta < 1`, d'Eon and Irving (2011) otherwise (below 0.2% relative
/// error for `eta` in [1, 10]).
pub fn fresnel_diffuse_reflectance(eta: f32) -> f32 {
    let inv = 1.0 / eta;
    if eta < 1.0 {
        0.0636 * inv + eta * (eta * -1.4399 + 0.7099) + 0.6681
    } else {
        let c = [0.919317f32, -3.4793, 6.75335, -7.80989, 4.98554, -1.36881];
        c.iter().rev().fold(0.0, |acc, &k| acc * inv + k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresnel_known_values() {
        assert!((fresnel_dielectric(1.0, 1.5) - 0.04).abs() < 1e-6);
        let c45 = std::f32::consts::FRAC_1_SQRT_2;
        assert!((fresnel_dielectric(c45, 1.5) - 0.0502399).abs() < 1e-6);
        assert!((fresnel_dielectric(10f32.to_radians().cos(), 1.0 / 1.5) - 0.0400830).abs() < 1e-6);
        assert_eq!(fresnel_dielectric(0.2, 1.0 / 1.5), 1.0);
    }

    /// The fits agree with the hemispherical average `2 int F(cos) cos dcos` computed by
    /// quadrature.
    #[test]
    fn diffuse_fresnel_fits_match_the_integral() {
        for eta in [1.0f32 / 1.5, 1.33, 1.5, 2.0] {
            let n = 20000;
            let integral: f64 = (0..n)
                .map(|k| {
                    let c = (k as f64 + 0.5) / n as f64;
                    2.0 * fresnel_dielectric(c as f32, eta) as f64 * c / n as f64
                })
                .sum();
            let fit = fresnel_diffuse_reflectance(eta) as f64;
            assert!(
                (fit - integral).abs() < 0.01 * integral.max(0.05),
                "eta {eta}: {fit} vs {integral}"
            );
        }
    }

    #[test]
    fn snell_and_reflection_law_hold() {
        let n = Vec3::Y;
        for k in 1..89 {
            let th = (k as f32).to_radians();
            let wo = Vec3::new(th.sin(), th.cos(), 0.0);
            let r = reflect(wo, n);
            assert!((r.dot(n) - wo.dot(n)).abs() < 1e-6 && (r.x + wo.x).abs() < 1e-6);
            let t = refract(wo, n, 1.5).expect("no TIR entering glass");
            // n1 sin(theta_i) = n2 sin(theta_t), with t pointing into the lower half-space.
            assert!(t.y < 0.0);
            assert!((th.sin() - 1.5 * t.x.abs()).abs() < 1e-5);
        }
    }

    /// The shared computation gives exactly what the separate ones give: the same
    /// transmitted direction (through `refracted`), the same reflectance, and TIR together.
    #[test]
    fn snell_fresnel_is_refract_and_fresnel_bit_for_bit() {
        let n = Vec3::new(0.2, 0.9, -0.1).normalize();
        for eta in [1.5f32, 1.0 / 1.5, 1.33, 1.0 / 2.4, 1.0] {
            for k in 0..=2000 {
                let th = (k as f32 * 0.045).to_radians();
                let tangent = n.cross(Vec3::X).normalize();
                let wo = (th.cos() * n + th.sin() * tangent).normalize();
                let cos_i = n.dot(wo);
                let split = snell_fresnel(cos_i, eta);
                assert_eq!(split.map_or(1.0, |(_, f)| f), fresnel_dielectric(cos_i, eta));
                let wt = split.map(|(cos_t, _)| refracted(wo, n, eta, cos_i.clamp(0.0, 1.0), cos_t));
                assert_eq!(wt, refract(wo, n, eta), "eta {eta}, theta {th}");
            }
        }
    }

    #[test]
    fn total_internal_reflection_past_critical_angle() {
        let crit = (1.0f32 / 1.5).asin();
        for k in 0..=900 {
            let th = (k as f32 * 0.1).to_radians();
            let wo = Vec3::new(th.sin(), th.cos(), 0.0);
            let t = refract(wo, Vec3::Y, 1.0 / 1.5);
            if th > crit + 1e-4 {
                assert!(t.is_none());
            } else if let Some(t) = t {
                assert!(t.is_finite());
            }
        }
    }
}
