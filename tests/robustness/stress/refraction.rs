//! Snell's law, total internal reflection and Fresnel at every angle; R + T = 1 against
//! the independently computed transmittance; and closed dielectrics (a glass sphere, nested,
//! touching and internally touching spheres, a glass mesh) in front of a uniform background.
//!
//! The whole-image truth used here: with no lights and a uniform background B, every path
//! that leaves the glass sees B, each interface splits weight F + (1 - F) = 1, and the radiance
//! factors 1/eta^2 cancel along any path that leaves every medium it entered. So every pixel
//! equals B (minus the weight of branches cut at `max_depth`), unless a ray's inside/outside
//! state flips, which leaves an uncancelled eta^2 or eta^-2 (a 2.25x or 0.44x error at 1.5).

use super::common::{build_scene, icosphere_obj, record, render};
use glam::Vec3;
use glint::math::Ray;
use glint::tracer::optics::{fresnel_dielectric, reflect, refract};
use glint::tracer::{RayCounters, Tracer};
use serde_json::json;

/// Fresnel transmittance from the amplitude transmission coefficients (Born and Wolf), a
/// formula independent of the reflectance one.
fn transmittance(cos_i: f64, eta: f64) -> Option<f64> {
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let t_par = 2.0 * cos_i / (eta * cos_i + cos_t);
    let t_perp = 2.0 * cos_i / (cos_i + eta * cos_t);
    Some(eta * cos_t / cos_i * 0.5 * (t_par * t_par + t_perp * t_perp))
}

#[test]
fn snell_tir_and_fresnel_at_every_angle() {
    let etas = [1.5f32, 1.0 / 1.5, 1.333, 1.0 / 1.333, 2.42, 1.0 / 2.42, 1.0];
    let steps = 100_000;
    let (mut nan, mut snell_worst, mut rt_worst, mut tir_wrong, mut not_unit) = (0u64, 0f64, 0f64, 0u64, 0u64);
    for &eta in &etas {
        let crit = if eta < 1.0 { (eta as f64).asin() } else { f64::INFINITY };
        for k in 0..=steps {
            let th = k as f64 / steps as f64 * std::f64::consts::FRAC_PI_2;
            let wo = Vec3::new(th.sin() as f32, th.cos() as f32, 0.0);
            let n = Vec3::Y;
            let r = reflect(wo, n);
            let f = fresnel_dielectric(wo.y, eta);
            if !r.is_finite() || !f.is_finite() || !(0.0..=1.0).contains(&f) {
                nan += 1;
            }
            match refract(wo, n, eta) {
                Some(t) => {
                    if !t.is_finite() {
                        nan += 1;
                        continue;
                    }
                    if (t.length() - 1.0).abs() > 1e-6 || t.y > 0.0 {
                        not_unit += 1;
                    }
                    if th > crit + 1e-6 {
                        tir_wrong += 1;
                    }
                    // n1 sin(theta_i) = n2 sin(theta_t), relative to the f32 input angle.
                    let sin_i = (wo.x as f64).hypot(0.0) / wo.as_dvec3().length();
                    let sin_t = (t.x as f64) / t.as_dvec3().length();
                    snell_worst = snell_worst.max((sin_i - eta as f64 * -sin_t).abs());
                    let tr = transmittance(wo.y as f64, eta as f64).unwrap_or(0.0);
                    rt_worst = rt_worst.max((f as f64 + tr - 1.0).abs());
                }
                None => {
                    if th < crit - 1e-6 {
                        tir_wrong += 1;
                    }
                    if f != 1.0 {
                        rt_worst = rt_worst.max((f as f64 - 1.0).abs());
                    }
                }
            }
        }
    }
    let exact = [
        (fresnel_dielectric(1.0, 1.5), 0.04f32),
        (fresnel_dielectric(std::f32::consts::FRAC_1_SQRT_2, 1.5), 0.0502399),
        (fresnel_dielectric(10f32.to_radians().cos(), 1.0 / 1.5), 0.0400830),
    ];
    let exact_worst = exact.iter().map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
    record(
        "refraction_optics",
        json!({"angles": steps + 1, "etas": etas, "nan_or_out_of_range": nan, "tir_misclassified": tir_wrong,
               "non_unit_or_wrong_side": not_unit, "snell_max_abs_error": snell_worst,
               "r_plus_t_max_error": rt_worst, "fresnel_exact_values_max_error": exact_worst,
               "fresnel": {"normal_1.5": exact[0].0, "45deg_1.5": exact[1].0, "10deg_inside": exact[2].0}}),
    );
    assert_eq!(nan, 0);
    assert_eq!(tir_wrong, 0);
    assert_eq!(not_unit, 0);
    assert!(snell_worst < 2e-6, "Snell's law off by {snell_worst}");
    assert!(rt_worst < 2e-6, "R + T - 1 = {rt_worst}");
    assert!(exact_worst < 1e-6, "Fresnel exact values off by {exact_worst}");
}

const BG: f32 = 0.5;

fn glass_scene(objects: &str, max_depth: u32, fresnel: bool) -> glint::scene::Scene {
    let toml = format!(
        r#"
[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
vfov_deg = 40.0
[render]
width = 64
height = 64
spp = 1
max_depth = {max_depth}
min_contribution = 1e-6
background = [{BG:?}, {BG:?}, {BG:?}]
[[materials]]
name = "glass"
albedo = [0.0, 0.0, 0.0]
transparency = 1.0
ior = 1.5
fresnel = {fresnel}
[[materials]]
name = "inner"
albedo = [0.0, 0.0, 0.0]
transparency = 1.0
ior = 1.2
fresnel = {fresnel}
{objects}
"#
    );
    let dir = super::common::asset_dir();
    build_scene(&toml, &dir)
}

fn sphere(c: [f32; 3], r: f32, m: &str) -> String {
    format!(
        "[[objects]]\nkind = \"sphere\"\ncenter = [{:?}, {:?}, {:?}]\nradius = {r:?}\nmaterial = \"{m}\"\n",
        c[0], c[1], c[2]
    )
}

/// Per-pixel figures of a glass render against the background.
#[derive(Default)]
struct Deviation {
    /// Largest relative excess over B: a gain no truncation can explain.
    max_gain: f64,
    /// Largest relative shortfall below B.
    max_loss: f64,
    /// Pixels more than 1e-4 away from B that are not black.
    off: usize,
    /// Pixels that came out black (a path cut at `max_depth`).
    black: usize,
    pixels: usize,
}

fn deviation(img: &[Vec3]) -> Deviation {
    let mut d = Deviation {
        pixels: img.len(),
        ..Default::default()
    };
    for p in img {
        for v in p.to_array() {
            let e = ((v - BG) / BG) as f64;
            d.max_gain = d.max_gain.max(e);
            d.max_loss = d.max_loss.max(-e);
        }
        if p.max_element() == 0.0 {
            d.black += 1;
        } else if (p.max_element() - BG).abs() > 1e-4 * BG || (p.min_element() - BG).abs() > 1e-4 * BG {
            d.off += 1;
        }
    }
    d
}

#[test]
fn closed_dielectrics_keep_the_medium() {
    let ico = icosphere_obj(3);
    let ico_name = ico.file_name().and_then(|s| s.to_str()).expect("name").to_string();
    let mesh = |shading: &str| {
        format!("[[objects]]\nkind = \"mesh\"\npath = \"{ico_name}\"\nmaterial = \"glass\"\nshading = \"{shading}\"\n")
    };
    let cases: Vec<(&str, String)> = vec![
        ("sphere", sphere([0.0; 3], 1.0, "glass")),
        ("sphere_far_1e4", String::new()),
        (
            "nested",
            sphere([0.0; 3], 1.0, "glass") + &sphere([0.1, 0.0, 0.0], 0.5, "inner"),
        ),
        (
            "touching",
            sphere([-0.5, 0.0, 0.0], 0.5, "glass") + &sphere([0.5, 0.0, 0.0], 0.5, "glass"),
        ),
        (
            "touching_inside",
            sphere([0.0; 3], 1.0, "glass") + &sphere([0.5, 0.0, 0.0], 0.5, "inner"),
        ),
        ("mesh_flat", mesh("flat")),
        ("mesh_smooth", mesh("smooth")),
    ];
    let mut rows = serde_json::Map::new();
    let mut fails = Vec::new();
    for (name, objects) in cases {
        let make = |fresnel: bool| {
            if name == "sphere_far_1e4" {
                // The same sphere and camera 1e4 away from the origin.
                let s = glass_scene(&sphere([1e4, 1e4, -1e4], 1.0, "glass"), 64, fresnel);
                let mut cam = s.camera;
                cam.position += Vec3::new(1e4, 1e4, -1e4);
                s.with_camera(cam)
            } else {
                glass_scene(&objects, if fresnel { 24 } else { 64 }, fresnel)
            }
        };
        // Without Fresnel every pixel is one path (refraction, or reflection under TIR): its
        // weight is exactly 1, or 0 if it is still inside after 64 segments.
        let (img, c1) = render(&make(false));
        let single = deviation(&img);
        // With Fresnel the ray tree branches; cut branches can only lose weight.
        let (img, c2) = render(&make(true));
        let tree = deviation(&img);
        rows.insert(
            name.into(),
            json!({"single_path_pixels_off": single.off, "single_path_trapped": single.black,
                   "single_path_max_gain": single.max_gain, "fresnel_max_gain": tree.max_gain,
                   "fresnel_max_loss": tree.max_loss, "pixels": single.pixels,
                   "nonfinite_samples": c1.nonfinite_samples + c2.nonfinite_samples,
                   "wrong_side_fixes": c1.wrong_side_fixes + c2.wrong_side_fixes,
                   "refraction_rays": c2.refraction}),
        );
        assert!(c1.refraction > 1000, "{name}: the glass is not in view");
        if single.off > 0 || tree.max_gain > 1e-4 || c1.nonfinite_samples + c2.nonfinite_samples > 0 {
            fails.push(format!(
                "{name}: {} single-path pixels off, Fresnel gain {}",
                single.off, tree.max_gain
            ));
        }
    }
    // Head-on through the centre: the ray bounces along the diameter; the sum over every
    // bounce must still come to B.
    let scene = glass_scene(&sphere([0.0; 3], 1.0, "glass"), 48, true);
    let mut c = RayCounters::default();
    let l = Tracer::new(&scene).radiance(&Ray::new(Vec3::new(0.0, 0.0, 4.0), Vec3::NEG_Z), 0, Vec3::ONE, &mut c);
    let head_on = ((l.x - BG) / BG).abs() as f64;
    rows.insert(
        "head_on".into(),
        json!({"rel_deviation": head_on, "rays": c.total_rays()}),
    );
    record("refraction_closed_dielectrics", serde_json::Value::Object(rows));
    assert!(head_on < 1e-4, "head-on glass sphere: {l} vs {BG}");
    assert!(fails.is_empty(), "{fails:?}");
}
