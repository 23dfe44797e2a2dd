//! The path integrator's BSDF: one material at one hit, as a mixture of lobes weighted as
//! the Whitted response weights them: `(1 - r - t) * local + r * mirror + t * dielectric`,
//! with `local` the material kind's own model:
//! - `lambert`: `albedo / pi`;
//! - `blinn_phong`: Lambert plus the energy-normalised Blinn-Phong lobe (as in Whitted);
//! - `metal`: GGX with Schlick's Fresnel (`F0 = albedo`), a Schlick-tinted mirror when
//!   smooth (Mitsuba's `roughconductor` / `conductor` with that Fresnel); with `metallic`
//!   below 1, `metallic * metal + (1 - metallic) * plastic` (glTF's Appendix B), each part
//!   chosen with its weight when sampling;
//! - `plastic`: Mitsuba's `roughplastic` / `plastic` (`nonlinear = false`, white specular).
//!
//! Albedo, roughness and metallic come from the material's textures at the hit
//! ([`Material::surface_at`]).
//!
//! Directions are world-space unit vectors pointing away from the surface; `n` and `ng` are
//! oriented toward `wo` (surfaces are two-sided), and the dielectric decides entering or
//! leaving by which side of `ng` the ray arrived on. A reflection lobe gives nothing below
//! the geometric surface, whatever the shading normal says.

use super::integrator::{dielectric_split, reflected_direction};
use crate::math::microfacet::{ggx_d, sample_visible_normal, smith_g1, visible_reflection_pdf};
use crate::math::optics::{fresnel_dielectric, fresnel_diffuse_reflectance, reflect};
use crate::math::warp::{Frame, ONE_MINUS_EPSILON, cosine_hemisphere_pdf, square_to_cosine_hemisphere};
use crate::scene::Material;
use crate::scene::material::{Coat, SurfacePoint};
use crate::scene_desc::MaterialKind;
use glam::Vec3;
use std::f32::consts::{FRAC_1_PI, PI};

/// The BSDF at one hit.
#[derive(Clone, Copy, Debug)]
pub struct Bsdf<'a> {
    m: &'a Material,
    /// The diffuse reflectance (or a metal's F0) at the hit (textures applied).
    albedo: Vec3,
    /// GGX alpha at the hit (0: smooth).
    alpha: f32,
    /// A metal's metal-lobe weight at the hit.
    metallic: f32,
    /// The rough coat's tables at the hit (None: smooth, or no coat).
    coat: Option<Coat<'a>>,
    frame: Frame,
    ng: Vec3,
    /// Whether `wo` is on the outside of the surface (the side `ng` pointed to before it was
    /// oriented toward `wo`).
    outside: bool,
    /// Selection probabilities of the local, mirror and dielectric lobes (summing to 1).
    p_local: f32,
    p_mirror: f32,
}

/// A sampled direction.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    pub wi: Vec3,
    /// `f * |cos(theta_i)| / pdf`, the lobe selection included.
    pub weight: Vec3,
    /// Solid-angle density (the lobe selection included); meaningless when `delta`.
    pub pdf: f32,
    /// From a delta lobe (mirror, smooth dielectric, smooth coat): no MIS for the next hit.
    pub delta: bool,
    /// The relative index crossed when the sample refracted (1 otherwise).
    pub eta: f32,
}

/// Schlick's Fresnel: `F0 + (1 - F0) (1 - cos)^5`.
#[inline]
pub fn schlick(f0: Vec3, cos: f32) -> Vec3 {
    let c = (1.0 - cos.clamp(0.0, 1.0)).powi(5);
    f0 + (Vec3::ONE - f0) * c
}

#[inline]
fn mean(c: Vec3) -> f32 {
    (c.x + c.y + c.z) * (1.0 / 3.0)
}

impl<'a> Bsdf<'a> {
    /// The BSDF of `m` at a hit with the surface values `s` (from [`Material::surface_at`]),
    /// shading normal `n` and geometric normal `ng`, both already oriented toward `wo`;
    /// `outside` says whether `wo` is on the front.
    pub fn new(m: &'a Material, s: &SurfacePoint<'a>, n: Vec3, ng: Vec3, outside: bool) -> Self {
        let local = m.local_weight();
        let total = local + m.reflectivity + m.transparency;
        let (p_local, p_mirror) = if m.reflectivity == 0.0 && m.transparency == 0.0 {
            // Most materials: the local lobe alone (what the divisions below give).
            (1.0, 0.0)
        } else if total > 0.0 {
            (local / total, m.reflectivity / total)
        } else {
            (1.0, 0.0)
        };
        Self {
            m,
            albedo: s.albedo,
            alpha: s.alpha,
            metallic: s.metallic,
            coat: s.coat,
            // Only the local lobe works in the shading frame; mirror and glass need `n`.
            frame: if p_local > 0.0 {
                Frame::new(n)
            } else {
                Frame {
                    s: Vec3::ZERO,
                    t: Vec3::ZERO,
                    n,
                }
            },
            ng,
            outside,
            p_local,
            p_mirror,
        }
    }

    /// Whether [`Self::sample`] reads its `u_lobe`: more than one lobe has weight, or the
    /// material's own response chooses between two (Blinn-Phong, plastic). When it does not,
    /// any `u_lobe` in [0, 1) gives the same sample.
    pub fn chooses(&self) -> bool {
        self.p_local < 1.0
            || matches!(self.m.kind, MaterialKind::BlinnPhong | MaterialKind::Plastic)
            || self.blends_plastic()
    }

    /// Whether a metal's plastic part has weight here.
    #[inline]
    fn blends_plastic(&self) -> bool {
        self.m.kind == MaterialKind::Metal && self.metallic < 1.0
    }

    /// Whether any lobe is not a delta (next-event estimation can reach it).
    pub fn has_smooth_lobe(&self) -> bool {
        self.p_local > 0.0
            && match self.m.kind {
                MaterialKind::Lambert => self.albedo.max_element() > 0.0,
                MaterialKind::BlinnPhong => self.albedo.max_element() > 0.0 || self.m.specular.max_element() > 0.0,
                MaterialKind::Metal => self.alpha > 0.0 || self.metallic < 1.0,
                MaterialKind::Plastic => true,
            }
    }

    /// `f * |cos(theta_i)|` of the non-delta lobes toward `wi`, and the density with which
    /// [`Self::sample`] produces `wi` from them.
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
        if self.p_local <= 0.0 || wi.dot(self.ng) <= 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        let (f, pdf) = if self.m.kind == MaterialKind::Lambert {
            // Only the cosines to the normal matter (the local z of `to_local`, bit for bit).
            let (cos_o, cos_i) = (wo.dot(self.frame.n), wi.dot(self.frame.n));
            if cos_o <= 0.0 || cos_i <= 0.0 {
                return (Vec3::ZERO, 0.0);
            }
            self.lambert_eval(cos_i)
        } else {
            let (wo_l, wi_l) = (self.frame.to_local(wo), self.frame.to_local(wi));
            if wo_l.z <= 0.0 || wi_l.z <= 0.0 {
                return (Vec3::ZERO, 0.0);
            }
            self.local_eval(wo_l, wi_l)
        };
        (f * self.m.local_weight(), pdf * self.p_local)
    }

    /// The local lobe's BRDF value `f` (without the cosine) for `wo`, `wi` above the shading
    /// normal: what Whitted shading multiplies a light's irradiance by.
    #[inline]
    pub fn local_brdf(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        // Whitted asks even where the local lobe has no weight (its result then scaled by 0).
        let frame = if self.p_local > 0.0 {
            self.frame
        } else {
            Frame::new(self.frame.n)
        };
        let (wo_l, wi_l) = (frame.to_local(wo), frame.to_local(wi));
        if wo_l.z <= 0.0 || wi_l.z <= 0.0 {
            return Vec3::ZERO;
        }
        self.local_eval(wo_l, wi_l).0 / wi_l.z
    }

    /// Samples a direction for `wo` with `u_lobe` (which lobe) and `u` (where in it).
    /// None when the sample carries nothing (below the surface, an absorbing lobe).
    #[inline]
    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: (f32, f32)) -> Option<BsdfSample> {
        let m = self.m;
        if u_lobe < self.p_local {
            let remapped = (u_lobe / self.p_local).min(ONE_MINUS_EPSILON);
            let mut s = self.local_sample(wo, remapped, u)?;
            if s.wi.dot(self.ng) <= 0.0 {
                return None;
            }
            s.weight *= m.local_weight() / self.p_local;
            s.pdf *= self.p_local;
            return Some(s);
        }
        let n = self.frame.n;
        if u_lobe < self.p_local + self.p_mirror {
            let (wi, _) = reflected_direction(wo, n, self.ng);
            return Some(BsdfSample {
                wi,
                weight: Vec3::splat(m.reflectivity / self.p_mirror),
                pdf: 0.0,
                delta: true,
                eta: 1.0,
            });
        }
        let p_dielectric = 1.0 - self.p_local - self.p_mirror;
        if p_dielectric <= 0.0 || m.transparency <= 0.0 {
            return None;
        }
        let scale = m.transparency / p_dielectric;
        let remapped = ((u_lobe - self.p_local - self.p_mirror) / p_dielectric).clamp(0.0, ONE_MINUS_EPSILON);
        let eta = if self.outside { m.ior } else { 1.0 / m.ior };
        let (wt, _, f) = dielectric_split(wo, n, self.ng, eta, m.fresnel);
        match wt {
            Some(wt) if remapped >= f => Some(BsdfSample {
                wi: wt,
                // Radiance is compressed by 1/eta^2 entering a denser medium (pbrt, Mitsuba).
                weight: Vec3::splat(scale / (eta * eta)),
                pdf: 0.0,
                delta: true,
                eta,
            }),
            _ => Some(BsdfSample {
                wi: reflected_direction(wo, n, self.ng).0,
                weight: Vec3::splat(scale),
                pdf: 0.0,
                delta: true,
                eta: 1.0,
            }),
        }
    }

    /// Lambert's `f * cos` and density for the incident cosine `cos_i` (> 0).
    #[inline]
    fn lambert_eval(&self, cos_i: f32) -> (Vec3, f32) {
        (self.albedo * (FRAC_1_PI * cos_i), cosine_hemisphere_pdf(cos_i))
    }

    /// The local lobe's `f * cos` and density, in the shading frame (both above it).
    #[inline]
    fn local_eval(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
        let m = self.m;
        match m.kind {
            MaterialKind::Lambert => self.lambert_eval(wi.z),
            MaterialKind::BlinnPhong => {
                let h = (wo + wi).normalize_or_zero();
                let ps = self.blinn_specular_probability();
                let s = m.shininess;
                let lobe = if h.z > 0.0 {
                    (s + 8.0) / (8.0 * PI) * h.z.powf(s)
                } else {
                    0.0
                };
                let f = (self.albedo * FRAC_1_PI + m.specular * lobe) * wi.z;
                let pdf_h = if h.z > 0.0 {
                    (s + 1.0) / (2.0 * PI) * h.z.powf(s)
                } else {
                    0.0
                };
                let wo_h = wo.dot(h);
                let pdf_spec = if wo_h > 0.0 { pdf_h / (4.0 * wo_h) } else { 0.0 };
                (f, ps * pdf_spec + (1.0 - ps) * cosine_hemisphere_pdf(wi.z))
            }
            MaterialKind::Metal if !self.blends_plastic() => self.metal_eval(wo, wi),
            MaterialKind::Metal => {
                let k = self.metallic;
                let (fm, pm) = if k > 0.0 {
                    self.metal_eval(wo, wi)
                } else {
                    (Vec3::ZERO, 0.0)
                };
                let (fp, pp) = self.plastic_eval(wo, wi);
                (fm * k + fp * (1.0 - k), pm * k + pp * (1.0 - k))
            }
            MaterialKind::Plastic => self.plastic_eval(wo, wi),
        }
    }

    /// The metal lobe's `f * cos` and density (nothing when smooth: that lobe is a delta).
    #[inline]
    fn metal_eval(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
        let alpha = self.alpha;
        if alpha <= 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        let h = (wo + wi).normalize();
        let d = ggx_d(h, alpha);
        let g = smith_g1(wo, h, alpha) * smith_g1(wi, h, alpha);
        let f = schlick(self.albedo, wo.dot(h));
        (f * (d * g / (4.0 * wo.z)), visible_reflection_pdf(wo, h, alpha))
    }

    fn blinn_specular_probability(&self) -> f32 {
        let (s, d) = (mean(self.m.specular), mean(self.albedo));
        if s + d > 0.0 { s / (s + d) } else { 0.0 }
    }

    /// Mitsuba's choice between a plastic's coat and its base: the coat's reflectance
    /// (`F` smooth, `1 - T` rough) weighted by the specular sampling weight
    /// `1 / (1 + mean(albedo))`, against the rest weighted by its complement.
    #[inline]
    fn plastic_specular_probability(&self, coat_reflectance: f32) -> f32 {
        let sw = 1.0 / (1.0 + mean(self.m.albedo));
        let (ps, pd) = (coat_reflectance * sw, (1.0 - coat_reflectance) * (1.0 - sw));
        if ps + pd > 0.0 { ps / (ps + pd) } else { 0.0 }
    }

    #[inline]
    fn plastic_eval(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
        let m = self.m;
        let eta = m.ior;
        let inv_eta2 = 1.0 / (eta * eta);
        let alpha = self.alpha;
        match &self.coat {
            None => {
                // Smooth coat: only the base is not a delta.
                let (fo, fi) = (fresnel_dielectric(wo.z, eta), fresnel_dielectric(wi.z, eta));
                let diffuse = self.albedo / (1.0 - fresnel_diffuse_reflectance(1.0 / eta));
                let f = diffuse * (FRAC_1_PI * wi.z * inv_eta2 * (1.0 - fo) * (1.0 - fi));
                let ps = self.plastic_specular_probability(fo);
                (f, (1.0 - ps) * cosine_hemisphere_pdf(wi.z))
            }
            Some(t) => {
                let h = (wo + wi).normalize();
                let d = ggx_d(h, alpha);
                let g = smith_g1(wo, h, alpha) * smith_g1(wi, h, alpha);
                let spec = fresnel_dielectric(wo.dot(h).max(0.0), eta) * d * g / (4.0 * wo.z);
                let (to, ti) = (t.transmittance(wo.z), t.transmittance(wi.z));
                let diffuse = self.albedo / (1.0 - t.internal_reflectance());
                let f = Vec3::splat(spec) + diffuse * (FRAC_1_PI * inv_eta2 * wi.z * to * ti);
                let ps = self.plastic_specular_probability(1.0 - to);
                let pdf = ps * visible_reflection_pdf(wo, h, alpha) + (1.0 - ps) * cosine_hemisphere_pdf(wi.z);
                (f, pdf)
            }
        }
    }

    /// Samples the local lobe (world-space result), `u_lobe` in [0, 1) choosing among its
    /// parts.
    #[inline]
    fn local_sample(&self, wo: Vec3, u_lobe: f32, u: (f32, f32)) -> Option<BsdfSample> {
        let m = self.m;
        let wo_l = self.frame.to_local(wo);
        if wo_l.z <= 0.0 {
            return None;
        }
        let smooth = |wi_l: Vec3| self.smooth_sample(wo_l, wi_l);
        match m.kind {
            MaterialKind::Lambert => {
                // `f cos / pdf` is the albedo: the cosines and 1/pi cancel, so no evaluation.
                let wi_l = square_to_cosine_hemisphere(u);
                if wi_l.z <= 0.0 || self.albedo.max_element() <= 0.0 {
                    return None;
                }
                Some(BsdfSample {
                    wi: self.frame.to_world(wi_l),
                    weight: self.albedo,
                    pdf: cosine_hemisphere_pdf(wi_l.z),
                    delta: false,
                    eta: 1.0,
                })
            }
            MaterialKind::BlinnPhong => {
                if u_lobe < self.blinn_specular_probability() {
                    let s = m.shininess;
                    let cos_h = u.0.powf(1.0 / (s + 1.0));
                    let sin_h = (1.0 - cos_h * cos_h).max(0.0).sqrt();
                    let phi = 2.0 * PI * u.1;
                    let h = Vec3::new(sin_h * phi.cos(), sin_h * phi.sin(), cos_h);
                    smooth(reflect(wo_l, h))
                } else {
                    smooth(square_to_cosine_hemisphere(u))
                }
            }
            MaterialKind::Metal => {
                let k = self.metallic;
                if k < 1.0 && u_lobe >= k {
                    let remapped = ((u_lobe - k) / (1.0 - k)).clamp(0.0, ONE_MINUS_EPSILON);
                    return self.plastic_sample(wo, wo_l, remapped, u);
                }
                if self.alpha <= 0.0 {
                    // The delta lobe, chosen with its own weight: that weight cancels.
                    let (wi, _) = reflected_direction(wo, self.frame.n, self.ng);
                    return Some(BsdfSample {
                        wi,
                        weight: schlick(self.albedo, wo_l.z),
                        pdf: 0.0,
                        delta: true,
                        eta: 1.0,
                    });
                }
                smooth(reflect(wo_l, sample_visible_normal(wo_l, self.alpha, u)))
            }
            MaterialKind::Plastic => self.plastic_sample(wo, wo_l, u_lobe, u),
        }
    }

    /// Samples a plastic coat and base (`wo_l` is `wo` in the shading frame).
    #[inline]
    fn plastic_sample(&self, wo: Vec3, wo_l: Vec3, u_lobe: f32, u: (f32, f32)) -> Option<BsdfSample> {
        let m = self.m;
        let smooth = |wi_l: Vec3| self.smooth_sample(wo_l, wi_l);
        match &self.coat {
            None => {
                let fo = fresnel_dielectric(wo_l.z, m.ior);
                let ps = self.plastic_specular_probability(fo);
                if u_lobe < ps {
                    let (wi, _) = reflected_direction(wo, self.frame.n, self.ng);
                    Some(BsdfSample {
                        wi,
                        weight: Vec3::splat(fo / ps),
                        pdf: 0.0,
                        delta: true,
                        eta: 1.0,
                    })
                } else {
                    smooth(square_to_cosine_hemisphere(u))
                }
            }
            Some(t) => {
                let ps = self.plastic_specular_probability(1.0 - t.transmittance(wo_l.z));
                if u_lobe < ps {
                    smooth(reflect(wo_l, sample_visible_normal(wo_l, self.alpha, u)))
                } else {
                    smooth(square_to_cosine_hemisphere(u))
                }
            }
        }
    }

    /// A non-delta sample `wi_l` (local frame) weighted by the local lobe's full `f * cos`
    /// over its full density (one-sample MIS over the lobe's parts, as Mitsuba does).
    #[inline]
    fn smooth_sample(&self, wo_l: Vec3, wi_l: Vec3) -> Option<BsdfSample> {
        if wi_l.z <= 0.0 {
            return None;
        }
        let (f, pdf) = self.local_eval(wo_l, wi_l);
        // NaN densities fail too.
        if pdf.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || f.max_element() <= 0.0 {
            return None;
        }
        Some(BsdfSample {
            wi: self.frame.to_world(wi_l),
            weight: f / pdf,
            pdf,
            delta: false,
            eta: 1.0,
        })
    }
}

#[cfg(test)]
#[path = "bsdf_tests.rs"]
mod tests;
