//! The isotropic GGX (Trowbridge-Reitz) microfacet distribution in a local frame (`z` the
//! normal), as Mitsuba 3's `MicrofacetDistribution` defines it: the distribution `D`,
//! Smith's separable shadowing-masking `G = G1(wi) G1(wo)`, and sampling of the visible
//! normals (Heitz 2018, "Sampling the GGX Distribution of Visible Normals"). Also the
//! rough-plastic energy tables (Mitsuba's `roughplastic`): how much light the rough coat
//! lets through at each angle, and how much of the base's diffuse light it reflects back.

use super::optics::{fresnel_dielectric, reflect};
use glam::Vec3;
use std::collections::HashMap;
use std::f32::consts::PI;
use std::sync::{Arc, Mutex, OnceLock};

/// `D(m)` for unit microfacet normal `m` (0 below the surface).
#[inline]
pub fn ggx_d(m: Vec3, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let t = (m.x * m.x + m.y * m.y) / a2 + m.z * m.z;
    let d = 1.0 / (PI * a2 * t * t);
    // As Mitsuba: no density where it would only carry rounding.
    if d * m.z > 1e-20 { d } else { 0.0 }
}

/// Smith's `G1(v, m)`: the fraction of microfacets with normal `m` visible from `v`; 0 when
/// `v` sees `m`'s back or comes from below.
#[inline]
pub fn smith_g1(v: Vec3, m: Vec3, alpha: f32) -> f32 {
    if v.dot(m) * v.z <= 0.0 {
        return 0.0;
    }
    let xy = alpha * alpha * (v.x * v.x + v.y * v.y);
    if xy == 0.0 {
        return 1.0;
    }
    let tan2 = xy / (v.z * v.z);
    2.0 / (1.0 + (1.0 + tan2).sqrt())
}

/// A microfacet normal distributed as the normals visible from `wi` (`wi.z > 0`):
/// density `D(m) G1(wi, m) max(0, wi . m) / wi.z`.
#[inline]
pub fn sample_visible_normal(wi: Vec3, alpha: f32, u: (f32, f32)) -> Vec3 {
    // Stretch to the alpha = 1 configuration, sample the projected hemisphere there.
    let vh = Vec3::new(alpha * wi.x, alpha * wi.y, wi.z).normalize();
    let len2 = vh.x * vh.x + vh.y * vh.y;
    let t1 = if len2 > 0.0 {
        Vec3::new(-vh.y, vh.x, 0.0) / len2.sqrt()
    } else {
        Vec3::X
    };
    let t2 = vh.cross(t1);
    let r = u.0.sqrt();
    let phi = 2.0 * PI * u.1;
    let (p1, p2) = (r * phi.cos(), r * phi.sin());
    let s = 0.5 * (1.0 + vh.z);
    let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * p2;
    let nh = p1 * t1 + p2 * t2 + (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt() * vh;
    // Unstretch.
    Vec3::new(alpha * nh.x, alpha * nh.y, nh.z.max(1e-6)).normalize()
}

/// The density of a reflected direction `wo` from `wi` when `m = normalize(wi + wo)` was
/// drawn by [`sample_visible_normal`]: `D(m) G1(wi, m) / (4 wi.z)`.
#[inline]
pub fn visible_reflection_pdf(wi: Vec3, m: Vec3, alpha: f32) -> f32 {
    if wi.z <= 0.0 {
        return 0.0;
    }
    ggx_d(m, alpha) * smith_g1(wi, m, alpha) / (4.0 * wi.z)
}

/// Gauss-Legendre nodes and weights on [-1, 1] (Newton's method on the Legendre polynomial).
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0f64, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let step = p1 / dp;
                x -= step;
                if step.abs() < 1e-15 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// The directional albedo of a smooth-dielectric-Fresnel GGX reflection lobe lit from
/// `cos_theta`: `int F(wi . m) G1(wo, m)` over the visible normals, by tensor Gauss-Legendre
/// quadrature of the sample space (Mitsuba's `eval_reflectance`: 32 nodes a side for
/// `eta > 1`, 128 otherwise, where total internal reflection makes the integrand sharp).
pub fn rough_reflectance(cos_theta: f32, alpha: f32, eta: f32) -> f32 {
    let res = if eta > 1.0 { 32 } else { 128 };
    let nodes = gauss_legendre(res);
    let mu = cos_theta.max(1e-6);
    let wi = Vec3::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
    let mut acc = 0.0f64;
    for &(x, wx) in &nodes {
        for &(y, wy) in &nodes {
            let u = ((0.5 * x + 0.5) as f32, (0.5 * y + 0.5) as f32);
            let m = sample_visible_normal(wi, alpha, u);
            let wo = reflect(wi, m);
            if wo.z <= 0.0 {
                continue;
            }
            let f = fresnel_dielectric(wi.dot(m).max(0.0), eta);
            acc += (smith_g1(wo, m, alpha) * f) as f64 * wx * wy;
        }
    }
    (acc * 0.25) as f32
}

/// Samples of the rough-plastic tables over `cos(theta)` in [0, 1].
pub const PLASTIC_TABLE_SIZE: usize = 64;

/// Mitsuba's rough-plastic energy bookkeeping for one (alpha, ior): the coat's external
/// transmittance `1 - R(mu)` at [`PLASTIC_TABLE_SIZE`] evenly spaced cosines, and its
/// internal diffuse reflectance `2 mean(R_int(mu) mu)` at the same cosines.
#[derive(Clone, Debug, PartialEq)]
pub struct PlasticTables {
    pub external_transmittance: [f32; PLASTIC_TABLE_SIZE],
    pub internal_reflectance: f32,
}

/// Plastic tables by the bits of (alpha, eta).
type TableCache = HashMap<(u32, u32), Arc<PlasticTables>>;

impl PlasticTables {
    /// Tables for GGX `alpha` and relative index `eta`, computed once per pair and shared.
    pub fn for_material(alpha: f32, eta: f32) -> Arc<PlasticTables> {
        static CACHE: OnceLock<Mutex<TableCache>> = OnceLock::new();
        let key = (alpha.to_bits(), eta.to_bits());
        let cache = CACHE.get_or_init(Default::default);
        if let Some(t) = cache.lock().ok().and_then(|c| c.get(&key).cloned()) {
            return t;
        }
        let t = Arc::new(Self::compute(alpha, eta));
        if let Ok(mut c) = cache.lock() {
            c.insert(key, t.clone());
        }
        t
    }

    fn compute(alpha: f32, eta: f32) -> Self {
        let mu = |i: usize| (i as f32 / (PLASTIC_TABLE_SIZE - 1) as f32).max(1e-6);
        let external_transmittance = std::array::from_fn(|i| 1.0 - rough_reflectance(mu(i), alpha, eta));
        let internal: f64 = (0..PLASTIC_TABLE_SIZE)
            .map(|i| (rough_reflectance(mu(i), alpha, 1.0 / eta) * mu(i)) as f64)
            .sum();
        Self {
            external_transmittance,
            internal_reflectance: (2.0 * internal / PLASTIC_TABLE_SIZE as f64) as f32,
        }
    }

    /// The external transmittance at `cos_theta`, linearly interpolated (Mitsuba's
    /// `lerp_gather`).
    #[inline]
    pub fn transmittance(&self, cos_theta: f32) -> f32 {
        let x = cos_theta.clamp(0.0, 1.0) * (PLASTIC_TABLE_SIZE - 1) as f32;
        let i = (x as usize).min(PLASTIC_TABLE_SIZE - 2);
        let w1 = x - i as f32;
        (1.0 - w1) * self.external_transmittance[i] + w1 * self.external_transmittance[i + 1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `D` is normalised: the projected microfacet area integrates to 1.
    #[test]
    fn ggx_projected_area_is_one() {
        for alpha in [0.05f32, 0.3, 0.8] {
            let n = 2000;
            let mut sum = 0.0f64;
            for i in 0..n {
                // cos(theta_m) from 0 to 1; int D cos dw = 2 pi int D(cos) cos dcos.
                let c = (i as f64 + 0.5) / n as f64;
                let s = (1.0 - c * c).sqrt();
                let m = Vec3::new(s as f32, 0.0, c as f32);
                sum += ggx_d(m, alpha) as f64 * c * 2.0 * std::f64::consts::PI / n as f64;
            }
            assert!((sum - 1.0).abs() < 2e-3 * (1.0 / alpha as f64), "alpha {alpha}: {sum}");
        }
    }

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        let q = gauss_legendre(8);
        let total: f64 = q.iter().map(|&(_, w)| w).sum();
        assert!((total - 2.0).abs() < 1e-12);
        let x6: f64 = q.iter().map(|&(x, w)| w * x.powi(6)).sum();
        assert!((x6 - 2.0 / 7.0).abs() < 1e-12);
    }

    /// With F = 1 (past the critical angle of an internal interface... here eta < 1 at
    /// grazing) the albedo is the fraction of reflected light not masked, <= 1; and at normal
    /// incidence for a smooth-ish surface it is the Fresnel reflectance.
    #[test]
    fn rough_reflectance_is_plausible() {
        let r = rough_reflectance(1.0, 0.01, 1.5);
        assert!((r - 0.04).abs() < 1e-3, "{r}");
        for mu in [0.1f32, 0.5, 0.9] {
            let r = rough_reflectance(mu, 0.5, 1.5);
            assert!(r > 0.0 && r < 1.0);
        }
        // A nearly smooth coat reflects back the smooth interface's hemispherical share of the
        // base's diffuse light (the fit Mitsuba's `plastic` uses); masking makes a rough coat's
        // share smaller.
        let smooth = PlasticTables::for_material(1e-3, 1.5).internal_reflectance;
        let fit = super::super::optics::fresnel_diffuse_reflectance(1.0 / 1.5);
        assert!((smooth - fit).abs() < 0.01, "{smooth} vs {fit}");
        let t = PlasticTables::for_material(0.25, 1.5);
        assert!(
            t.internal_reflectance > 0.3 && t.internal_reflectance < smooth,
            "{}",
            t.internal_reflectance
        );
        assert!(t.transmittance(1.0) > 0.9 && t.transmittance(0.0) < t.transmittance(1.0));
    }
}
