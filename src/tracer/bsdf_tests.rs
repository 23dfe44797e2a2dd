//! The BSDF against its own definitions: samples distributed as `pdf` says (a chi-square
//! test over the sphere, as pbrt-v4's and Mitsuba's BSDF tests do), `eval`'s density
//! integrating to the non-delta share, sample weights equal to `f cos / pdf`, and energy
//! conservation (directional albedo <= 1) at every incident angle.

use super::*;
use crate::math::sampling::{hash4, unit_f32};
use crate::scene_desc::MaterialDesc;
use std::f64::consts::PI as PI64;

fn material(kind: MaterialKind, albedo: [f32; 3], roughness: f32, edit: impl Fn(&mut MaterialDesc)) -> Material {
    let mut d = MaterialDesc::lambert("m", albedo);
    d.kind = kind;
    d.roughness = roughness;
    edit(&mut d);
    Material::from_desc(&d)
}

/// Materials with non-delta lobes to test, with names for messages.
fn smooth_cases() -> Vec<(&'static str, Material)> {
    vec![
        ("lambert", material(MaterialKind::Lambert, [0.7, 0.5, 0.3], 0.0, |_| {})),
        (
            "blinn_phong",
            material(MaterialKind::BlinnPhong, [0.4, 0.4, 0.4], 0.0, |d| {
                d.specular = [0.3; 3];
                d.shininess = 40.0;
            }),
        ),
        (
            "rough metal 0.3",
            material(MaterialKind::Metal, [0.9, 0.6, 0.3], 0.3, |_| {}),
        ),
        ("rough metal 0.8", material(MaterialKind::Metal, [1.0; 3], 0.8, |_| {})),
        (
            "rough plastic 0.25",
            material(MaterialKind::Plastic, [0.2, 0.4, 0.7], 0.25, |_| {}),
        ),
        (
            "rough plastic 0.6",
            material(MaterialKind::Plastic, [0.9; 3], 0.6, |d| d.ior = 1.33),
        ),
        (
            "smooth plastic",
            material(MaterialKind::Plastic, [0.5, 0.5, 0.5], 0.0, |_| {}),
        ),
        (
            "rough metal 0.4 blended, metallic 0.35",
            material(MaterialKind::Metal, [0.9, 0.5, 0.2], 0.4, |d| d.metallic = Some(0.35)),
        ),
        (
            "smooth metal blended, metallic 0.6",
            material(MaterialKind::Metal, [0.3, 0.6, 0.9], 0.0, |d| d.metallic = Some(0.6)),
        ),
        (
            "lambert with mirror and glass",
            material(MaterialKind::Lambert, [0.8; 3], 0.0, |d| {
                d.reflectivity = 0.2;
                d.transparency = 0.3;
            }),
        ),
    ]
}

fn uniform(k: u64, stream: u32) -> f32 {
    unit_f32(hash4(0x5eed, k as u32, (k >> 32) as u32, stream, 7))
}

fn wo_at(theta_deg: f32) -> Vec3 {
    let t = theta_deg.to_radians();
    Vec3::new(t.sin(), 0.0, t.cos())
}

fn bsdf(m: &Material) -> Bsdf<'_> {
    Bsdf::new(m, &m.surface_at(None, None), Vec3::Z, Vec3::Z, true)
}

/// The regularised upper incomplete gamma function Q(a, x) (Numerical Recipes' series and
/// continued fraction): the chi-square survival function is Q(dof / 2, chi2 / 2).
fn gamma_q(a: f64, x: f64) -> f64 {
    let ln_gamma_a = ln_gamma(a);
    if x < a + 1.0 {
        let (mut sum, mut del, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..1000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * (-x + a * x.ln() - ln_gamma_a).exp()
    } else {
        let (mut b, mut c, mut d) = (x + 1.0 - a, 1.0 / 1e-300, 1.0 / (x + 1.0 - a));
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            d = if d.abs() < 1e-300 { 1e-300 } else { d };
            c = b + an / c;
            c = if c.abs() < 1e-300 { 1e-300 } else { c };
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (-x + a * x.ln() - ln_gamma_a).exp() * h
    }
}

/// Lanczos approximation of ln(Gamma(x)).
fn ln_gamma(x: f64) -> f64 {
    let c = [
        76.18009172947146,
        -86.50532032941677,
        24.01409824083091,
        -1.231739572450155,
        0.1208650973866179e-2,
        -0.5395239384953e-5,
    ];
    let mut y = x;
    let tmp = x + 5.5 - (x + 0.5) * (x + 5.5).ln();
    let mut ser = 1.000000000190015;
    for k in c {
        y += 1.0;
        ser += k / y;
    }
    -tmp + (2.5066282746310005 * ser / x).ln()
}

#[test]
fn incomplete_gamma_matches_known_chi_square_quantiles() {
    // P(chi2 with 10 dof > 18.307) = 0.05; with 1 dof > 3.841 = 0.05.
    assert!((gamma_q(5.0, 18.307 / 2.0) - 0.05).abs() < 1e-3);
    assert!((gamma_q(0.5, 3.841 / 2.0) - 0.05).abs() < 1e-3);
}

const THETA_BINS: usize = 10;
const PHI_BINS: usize = 20;

fn bin_of(w: Vec3) -> Option<usize> {
    if w.z <= 0.0 {
        return None;
    }
    let cos = w.z.clamp(0.0, 1.0) as f64;
    // Bins uniform in cos(theta) over the upper hemisphere: equal solid angle each.
    let i = ((1.0 - cos) * THETA_BINS as f64).floor().min((THETA_BINS - 1) as f64) as usize;
    let phi = (w.y as f64).atan2(w.x as f64).rem_euclid(2.0 * PI64);
    let j = (phi / (2.0 * PI64) * PHI_BINS as f64)
        .floor()
        .min((PHI_BINS - 1) as f64) as usize;
    Some(i * PHI_BINS + j)
}

/// The expected share of samples in each bin: `pdf` integrated over the bin by a fine
/// midpoint rule.
fn expected_shares(b: &Bsdf, wo: Vec3) -> Vec<f64> {
    let sub = 24;
    let mut shares = vec![0.0f64; THETA_BINS * PHI_BINS];
    let d_cos = 1.0 / (THETA_BINS * sub) as f64;
    let d_phi = 2.0 * PI64 / (PHI_BINS * sub) as f64;
    for i in 0..THETA_BINS * sub {
        let cos = 1.0 - (i as f64 + 0.5) * d_cos;
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        for j in 0..PHI_BINS * sub {
            let phi = (j as f64 + 0.5) * d_phi;
            let wi = Vec3::new((sin * phi.cos()) as f32, (sin * phi.sin()) as f32, cos as f32);
            let (_, pdf) = b.eval(wo, wi);
            shares[(i / sub) * PHI_BINS + j / sub] += pdf as f64 * d_cos * d_phi;
        }
    }
    shares
}

/// Samples land in each bin as often as `pdf` says (Pearson's chi-square, bins with fewer
/// than 5 expected samples pooled), and `eval`'s density integrates to the share of samples
/// that are not from a delta lobe.
#[test]
fn samples_follow_the_pdf() {
    let n = 200_000u64;
    let cases = smooth_cases();
    let tests = (cases.len() * 3) as f64;
    for (name, m) in &cases {
        for theta in [10.0f32, 45.0, 80.0] {
            let b = bsdf(m);
            let wo = wo_at(theta);
            let mut observed = vec![0.0f64; THETA_BINS * PHI_BINS];
            let mut smooth_samples = 0u64;
            for k in 0..n {
                let u = (uniform(k, 1), uniform(k, 2));
                let Some(s) = b.sample(wo, uniform(k, 0), u) else {
                    continue;
                };
                if s.delta {
                    continue;
                }
                smooth_samples += 1;
                if let Some(i) = bin_of(s.wi) {
                    observed[i] += 1.0;
                }
                // The weight is f cos / pdf of the sampled direction.
                let (f, pdf) = b.eval(wo, s.wi);
                let expect = f / pdf;
                assert!(
                    (s.weight - expect).abs().max_element() <= 1e-3 * expect.max_element().max(1e-3),
                    "{name} at {theta}: weight {:?} vs f/pdf {expect:?}",
                    s.weight
                );
                assert!((s.pdf - pdf).abs() <= 1e-3 * pdf, "{name}: pdf {} vs {pdf}", s.pdf);
            }
            let shares = expected_shares(&b, wo);
            let mass: f64 = shares.iter().sum();
            let smooth_share = smooth_samples as f64 / n as f64;
            assert!(
                (mass - smooth_share).abs() < 0.01,
                "{name} at {theta}: pdf integrates to {mass}, but {smooth_share} of samples are not delta"
            );
            // Pool small bins, then Pearson's statistic against the density's own shares.
            let (mut chi2, mut dof, mut pool_o, mut pool_e) = (0.0f64, 0i32, 0.0f64, 0.0f64);
            for (o, s) in observed.iter().zip(&shares) {
                let e = s * n as f64;
                if e < 5.0 {
                    pool_o += o;
                    pool_e += e;
                } else {
                    chi2 += (o - e) * (o - e) / e;
                    dof += 1;
                }
            }
            if pool_e >= 5.0 {
                chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
                dof += 1;
            }
            let p = gamma_q((dof - 1).max(1) as f64 / 2.0, chi2 / 2.0);
            // Sidak's correction for the number of tests at an overall 1% level.
            let alpha = 1.0 - 0.99f64.powf(1.0 / tests);
            assert!(
                p > alpha,
                "{name} at {theta} deg: chi2 {chi2:.1} with {dof} bins, p = {p:.2e}"
            );
        }
    }
}

/// The directional albedo (the mean sample weight, delta lobes included) of albedo-1
/// materials stays at most 1 at every incident angle: no BSDF creates energy.
#[test]
fn every_bsdf_conserves_energy() {
    let white = [1.0f32; 3];
    let mut cases = vec![
        ("lambert", material(MaterialKind::Lambert, white, 0.0, |_| {})),
        (
            "blinn_phong",
            // The lobe's normalisation (s + 8) / (8 pi) is the usual approximation: near normal
            // incidence it reflects up to 6% more than `specular` (docs/scene-format.md).
            material(MaterialKind::BlinnPhong, [0.5; 3], 0.0, |d| {
                d.specular = [0.45; 3];
                d.shininess = 20.0;
            }),
        ),
        ("smooth metal", material(MaterialKind::Metal, white, 0.0, |_| {})),
        ("smooth plastic", material(MaterialKind::Plastic, white, 0.0, |_| {})),
        (
            "glass",
            material(MaterialKind::Lambert, white, 0.0, |d| d.transparency = 1.0),
        ),
        (
            "mirror",
            material(MaterialKind::Lambert, white, 0.0, |d| d.reflectivity = 1.0),
        ),
    ];
    for r in [0.1f32, 0.4, 0.9] {
        cases.push(("rough metal", material(MaterialKind::Metal, white, r, |_| {})));
        cases.push(("rough plastic", material(MaterialKind::Plastic, white, r, |_| {})));
        cases.push((
            "blended metal",
            material(MaterialKind::Metal, white, r, |d| d.metallic = Some(0.5)),
        ));
    }
    cases.push((
        "smooth blended metal",
        material(MaterialKind::Metal, white, 0.0, |d| d.metallic = Some(0.3)),
    ));
    let n = 100_000u64;
    for (name, m) in &cases {
        for theta in [0.0f32, 30.0, 60.0, 85.0, 89.5] {
            let b = bsdf(m);
            let wo = wo_at(theta);
            let mut total = Vec3::ZERO.as_dvec3();
            for k in 0..n {
                if let Some(s) = b.sample(wo, uniform(k, 0), (uniform(k, 1), uniform(k, 2))) {
                    total += s.weight.as_dvec3();
                }
            }
            let albedo = total / n as f64;
            assert!(
                albedo.max_element() <= 1.0 + 0.01,
                "{name} at {theta} deg reflects {albedo:?}"
            );
        }
    }
}

/// Mitsuba's plastic keeps the energy it promises: a white rough or smooth plastic reflects
/// most of the light at normal incidence (the coat's internal reflection is compensated by
/// the `1 / (1 - R_int)` factor), and a black one only the coat's reflection.
#[test]
fn plastic_albedo_follows_its_bookkeeping() {
    let n = 200_000u64;
    let albedo_of = |m: &Material, theta: f32| {
        let b = bsdf(m);
        let mut t = 0.0f64;
        for k in 0..n {
            if let Some(s) = b.sample(wo_at(theta), uniform(k, 0), (uniform(k, 1), uniform(k, 2))) {
                t += s.weight.x as f64;
            }
        }
        t / n as f64
    };
    let black = material(MaterialKind::Plastic, [0.0; 3], 0.0, |_| {});
    // Normal incidence on ior 1.5: F = 0.04.
    assert!((albedo_of(&black, 0.0) - 0.04).abs() < 1e-3);
    let white = material(MaterialKind::Plastic, [1.0; 3], 0.0, |_| {});
    let a = albedo_of(&white, 0.0);
    assert!(a > 0.9 && a <= 1.01, "white smooth plastic reflects {a}");
}

/// Schlick's Fresnel with F0 = 1 is 1 at every angle (a white metal is a perfect mirror);
/// with F0 < 1 it rises to 1 at grazing.
#[test]
fn schlick_limits() {
    for c in [0.0f32, 0.3, 1.0] {
        assert_eq!(schlick(Vec3::ONE, c), Vec3::ONE);
    }
    assert!((schlick(Vec3::splat(0.04), 1.0).x - 0.04).abs() < 1e-7);
    assert!((schlick(Vec3::splat(0.04), 0.0).x - 1.0).abs() < 1e-6);
}

/// A BSDF that says it makes no choice gives the same sample for any `u_lobe` (the path
/// integrator then skips drawing one); the ones that choose do read it.
#[test]
fn bsdfs_that_make_no_choice_ignore_u_lobe() {
    let white = [1.0f32; 3];
    let cases = [
        (material(MaterialKind::Lambert, [0.5; 3], 0.0, |_| {}), false),
        (material(MaterialKind::Metal, white, 0.3, |_| {}), false),
        (material(MaterialKind::Metal, white, 0.0, |_| {}), false),
        (material(MaterialKind::Plastic, [0.5; 3], 0.3, |_| {}), true),
        (material(MaterialKind::BlinnPhong, [0.5; 3], 0.0, |_| {}), true),
        (
            material(MaterialKind::Lambert, [0.5; 3], 0.0, |d| d.reflectivity = 0.3),
            true,
        ),
        (
            material(MaterialKind::Lambert, white, 0.0, |d| d.transparency = 1.0),
            true,
        ),
    ];
    for (m, chooses) in &cases {
        let b = bsdf(m);
        assert_eq!(b.chooses(), *chooses, "{:?}", m.kind);
        if *chooses {
            continue;
        }
        let wo = wo_at(40.0);
        for k in 0..200u64 {
            let u = (uniform(k, 1), uniform(k, 2));
            let a = b
                .sample(wo, 0.0, u)
                .map(|s| (s.wi.to_array(), s.weight.to_array(), s.pdf));
            let c = b
                .sample(wo, uniform(k, 0), u)
                .map(|s| (s.wi.to_array(), s.weight.to_array(), s.pdf));
            assert_eq!(a, c, "{:?}", m.kind);
        }
    }
}

/// A metal of metallic `k` is `k` times the metal plus `1 - k` times the plastic of the same
/// albedo, roughness and ior, in value and in density (glTF's Appendix B mix); metallic 1 is
/// the plain metal bit for bit.
#[test]
fn metallic_blends_metal_and_plastic() {
    let albedo = [0.8, 0.6, 0.2];
    for roughness in [0.0f32, 0.3, 0.7] {
        let metal = material(MaterialKind::Metal, albedo, roughness, |_| {});
        let plastic = material(MaterialKind::Plastic, albedo, roughness, |_| {});
        let one = material(MaterialKind::Metal, albedo, roughness, |d| d.metallic = Some(1.0));
        for k in [0.0f32, 0.25, 0.8] {
            let blend = material(MaterialKind::Metal, albedo, roughness, |d| d.metallic = Some(k));
            for (a, b) in [(10.0f32, 30.0f32), (45.0, 60.0), (70.0, 5.0)] {
                let wo = wo_at(a);
                let phi = 2.0f32;
                let t = b.to_radians();
                let wi = Vec3::new(t.sin() * phi.cos(), t.sin() * phi.sin(), t.cos());
                let (fm, pm) = bsdf(&metal).eval(wo, wi);
                let (fp, pp) = bsdf(&plastic).eval(wo, wi);
                let (f, p) = bsdf(&blend).eval(wo, wi);
                let expect = fm * k + fp * (1.0 - k);
                assert!(
                    (f - expect).abs().max_element() <= 1e-6 * expect.max_element().max(1.0),
                    "roughness {roughness}, metallic {k}: {f} vs {expect}"
                );
                assert!((p - (pm * k + pp * (1.0 - k))).abs() <= 1e-6 * p.max(1.0));
                let (f1, p1) = bsdf(&one).eval(wo, wi);
                assert_eq!((f1, p1), (fm, pm), "metallic 1 is the metal");
            }
        }
    }
}

/// A textured roughness reads the coat tables of its two neighbouring levels: at a level's own
/// roughness that is exactly the untextured material's table.
#[test]
fn textured_roughness_meets_the_exact_coat_at_each_level() {
    use crate::scene::texture::{Texture, TextureMap};
    use crate::scene_desc::TextureWrap;
    use glam::Vec2;
    for (level, roughness) in [(8usize, 0.5f32), (12, 0.75)] {
        let exact = material(MaterialKind::Plastic, [0.5; 3], roughness, |_| {});
        let mut textured = material(MaterialKind::Plastic, [0.5; 3], 0.0, |_| {});
        let t = Texture::from_linear(1, 1, vec![Vec3::new(0.0, roughness, 0.0)], "r").expect("valid");
        textured.set_surface_map(TextureMap::new(std::sync::Arc::new(t), TextureWrap::Repeat));
        let s = textured.surface_at(Some(Vec2::splat(0.5)), None);
        assert_eq!(s.alpha, exact.alpha);
        let coat = s.coat.expect("rough");
        let tables = exact.plastic.as_deref().expect("rough");
        for c in [0.05f32, 0.5, 0.95] {
            assert_eq!(coat.transmittance(c), tables.transmittance(c), "level {level}, cos {c}");
        }
        assert_eq!(coat.internal_reflectance(), tables.internal_reflectance);
        // Without coordinates the material's own values stand.
        assert_eq!(textured.surface_at(None, None).alpha, 0.0);
    }
}
