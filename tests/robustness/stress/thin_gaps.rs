//! Thin gaps and near lights. An occluder (a quad, and a sphere) a hair above a floor
//! must still shadow it, at the origin and far from it; a point light close to (or on) a
//! surface must give the closed-form radiance, finite, never Inf or NaN.

use super::common::{asset_dir, build_scene, f, record, render, repo_assets, v3};
use glam::{DVec3, Vec3};
use glint::math::Ray;
use glint::tracer::{RayCounters, Tracer};
use serde_json::json;

fn floor_toml(at: Vec3, extra: &str, light: &str) -> String {
    format!(
        r#"
[camera]
position = {cam}
look_at = {at}
up = [0.0, 0.0, -1.0]
[render]
width = 32
height = 32
spp = 1
max_depth = 2
[[materials]]
name = "m"
albedo = [0.5, 0.5, 0.5]
{light}
[[objects]]
kind = "mesh"
path = "{floor}"
material = "m"
scale = [{fs}, 1.0, {fs}]
translate = {at}
{extra}
"#,
        cam = v3(at + Vec3::new(0.0, 3.0, 0.0)),
        at = v3(at),
        floor = repo_assets().join("floor.obj").display(),
        fs = f(10.0 * at.length().max(1.0)),
    )
}

const SUN: &str = "[[lights]]\nkind = \"directional\"\ndirection = [0.1, -1.0, 0.05]\nintensity = 2.0\n";

/// Radiance seen by a ray starting inside the gap, looking straight down at the floor.
/// The occluders are `size` wide (a quad of side 2 size, a sphere of radius size).
fn gap_radiance(at: Vec3, h: f32, size: f32, occluder: &str) -> (f32, RayCounters) {
    let extra = match occluder {
        "quad" => format!(
            "[[objects]]\nkind = \"mesh\"\npath = \"{}\"\nmaterial = \"m\"\nscale = [{s2}, 1.0, {s2}]\ntranslate = {}\n",
            repo_assets().join("floor.obj").display(),
            v3(at + Vec3::new(0.0, h, 0.0)),
            s2 = f(2.0 * size),
        ),
        "sphere" => format!(
            "[[objects]]\nkind = \"sphere\"\ncenter = {}\nradius = {}\nmaterial = \"m\"\n",
            v3(at + Vec3::new(0.0, size + h, 0.0)),
            f(size)
        ),
        _ => String::new(),
    };
    let scene = build_scene(&floor_toml(at, &extra, SUN), &asset_dir());
    let mut c = RayCounters::default();
    // Start between floor and occluder (or on the floor when the gap is below an ulp: the
    // primary ray then leaves the floor point itself, which is what a bounce would do), in the
    // built scene's frame (relative to its local origin).
    let o = (at.as_dvec3() + DVec3::new(0.0, f64::from(h) * 0.5, 0.0) - scene.origin).as_vec3();
    let l = Tracer::new(&scene).radiance(&Ray::new(o, Vec3::NEG_Y), 0, Vec3::ONE, &mut c);
    (l.x, c)
}

#[test]
fn hairline_occluders_still_shadow() {
    let mut rows = Vec::new();
    let mut failures = Vec::new();
    for m in [0.0f32, 1.0, 1e2, 1e4] {
        let at = Vec3::new(0.7, 1.0, -0.4).normalize() * m;
        let size = m.max(1.0);
        let (open, _) = gap_radiance(at, 1e-3, size, "none");
        assert!(open > 0.0, "unoccluded floor is lit");
        for occ in ["quad", "sphere"] {
            // The smallest gap, going down by decades, that is still shadowed; every larger gap
            // must be shadowed too.
            let mut smallest = f32::NAN;
            for k in 2..=12 {
                let h = 10f32.powi(-k) * size;
                let (l, _) = gap_radiance(at, h, size, occ);
                if l == 0.0 {
                    smallest = h;
                } else {
                    break;
                }
            }
            let rel = smallest / m.max(1.0);
            // The shadow ray leaves from the hit point pushed out by its error bound,
            // gamma(7) |p| ~ 4.2e-7 |p| for a triangle; gaps above ~10x that must hold.
            if rel.is_nan() || rel > 1e-5 {
                failures.push(format!("{occ} at |p| = {m}: smallest shadowing gap {smallest}"));
            }
            rows.push(
                json!({"occluder": occ, "distance_from_origin": m, "smallest_shadowing_gap": smallest,
                             "smallest_gap_relative": rel}),
            );
        }
    }
    record("thin_gaps", json!({"cases": rows}));
    assert!(failures.is_empty(), "{failures:?}");
}

#[test]
fn near_point_lights_stay_finite_and_exact() {
    let mut rows = Vec::new();
    let mut worst_rel = 0f64;
    let mut nonfinite = 0u64;
    let intensity = 10.0f32;
    for m in [0.0f32, 1e3] {
        let at = Vec3::new(0.3, 1.0, 0.2).normalize() * m;
        for k in 0..=16 {
            let d = if k == 16 { 0.0 } else { 10f32.powi(-k) };
            let light = format!(
                "[[lights]]\nkind = \"point\"\nposition = {}\nintensity = {}\n",
                v3(at + Vec3::new(0.0, d, 0.0)),
                f(intensity)
            );
            let scene = build_scene(&floor_toml(at, "", &light), &asset_dir());
            // The whole image: every pixel finite, no sample discarded.
            let (img, c) = render(&scene);
            let bad = img.iter().filter(|p| !p.is_finite()).count() as u64 + c.nonfinite_samples;
            nonfinite += bad;
            // The floor point right below the light, against E = I / d^2 (cos = 1).
            let mut rc = RayCounters::default();
            // In the built scene's frame: relative to its local origin, then f32.
            let local = |p: f64, axis: usize| (p - scene.origin[axis]) as f32;
            let o = (at.as_dvec3() + DVec3::new(0.0, 2.0, 0.0) - scene.origin).as_vec3();
            let l = Tracer::new(&scene).radiance(&Ray::new(o, Vec3::NEG_Y), 0, Vec3::ONE, &mut rc);
            // The light's true offset from the floor after both were rounded to f32 (in the
            // file, then relative to the origin).
            let dy = local(f64::from(at.y + d), 1) as f64 - local(f64::from(at.y), 1) as f64;
            let expected = if dy > 0.0 {
                0.5 / std::f64::consts::PI * intensity as f64 / (dy * dy)
            } else {
                0.0
            };
            let rel = if expected > 0.0 {
                (l.x as f64 - expected).abs() / expected
            } else {
                l.x as f64
            };
            // The hit point itself is only known to a few ulps of |p|, so d^2 carries a relative
            // error of about 2 ulp(|p|) / d; beyond that the radiance must be exact.
            let m_local = (at.as_dvec3() - scene.origin).length() as f32;
            let ulp = (m_local.max(1.0).next_up() - m_local.max(1.0)) as f64;
            let allowed = 1e-5 + 16.0 * ulp / dy.max(f64::MIN_POSITIVE);
            if dy > 0.0 {
                worst_rel = worst_rel.max(rel / allowed * 1e-5);
            }
            if !l.is_finite() {
                nonfinite += 1;
            }
            rows.push(
                json!({"distance_from_origin": m, "light_height": d, "radiance_below": l.x,
                             "expected": expected, "rel_error": rel, "nonfinite_pixels": bad}),
            );
        }
    }
    // worst_rel is scaled so that 1e-5 is the allowed error (1e-5 plus the f32 position limit).
    record(
        "near_lights",
        json!({"nonfinite": nonfinite, "worst_rel_error_scaled": worst_rel, "cases": rows}),
    );
    assert_eq!(nonfinite, 0, "a near light produced Inf or NaN");
    assert!(worst_rel < 1e-5, "near-light radiance off by {worst_rel}");
}
