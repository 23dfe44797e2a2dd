//! Accuracy against truth: every pixel of a Lambert sphere under a point light against the
//! box-filtered closed form. The radiance at a visible point is `albedo / pi * I * cos / d^2`
//! (the sphere is convex, so nothing else shadows it); each pixel's value is that radiance
//! averaged over the pixel's square (Glint's box filter), integrated here in f64 on a 64 x 64
//! grid of sub-pixel points through the documented camera model.

use super::common::{asset_dir, build_scene, record, render};
use glam::DVec3;
use serde_json::json;

const W: u32 = 48;
const H: u32 = 40;
const SUB: u32 = 64;
const ALBEDO: f64 = 0.6;
const INTENSITY: f64 = 40.0;

fn light() -> DVec3 {
    DVec3::new(3.0, 4.0, 2.0)
}

/// Radiance along the camera ray through film point (fx, fy), in f64.
fn radiance(fx: f64, fy: f64, eye: DVec3, fwd: DVec3, right: DVec3, up: DVec3, tan_half: f64) -> Option<f64> {
    let aspect = W as f64 / H as f64;
    let sx = (2.0 * fx / W as f64 - 1.0) * tan_half * aspect;
    let sy = (1.0 - 2.0 * fy / H as f64) * tan_half;
    let d = (fwd + sx * right + sy * up).normalize();
    // Unit sphere at the origin.
    let b = eye.dot(d);
    let c = eye.length_squared() - 1.0;
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    let p = eye + t * d;
    let n = p.normalize();
    let to = light() - p;
    let d2 = to.length_squared();
    let cos = n.dot(to / d2.sqrt()).max(0.0);
    Some(ALBEDO / std::f64::consts::PI * INTENSITY * cos / d2)
}

#[test]
fn lambert_sphere_every_pixel_against_closed_form() {
    let toml = format!(
        r#"
[camera]
position = [0.3, 0.5, 4.0]
look_at = [0.0, 0.0, 0.0]
vfov_deg = 35.0
[render]
width = {W}
height = {H}
spp = 256
max_depth = 0
[[materials]]
name = "m"
albedo = [{ALBEDO:?}, {ALBEDO:?}, {ALBEDO:?}]
[[lights]]
kind = "point"
position = [3.0, 4.0, 2.0]
intensity = {INTENSITY:?}
[[objects]]
kind = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "m"
"#
    );
    let scene = build_scene(&toml, &asset_dir());
    let (img, c) = render(&scene);
    let eye = DVec3::new(0.3, 0.5, 4.0);
    let fwd = (-eye).normalize();
    let right = fwd.cross(DVec3::Y).normalize();
    let up = right.cross(fwd);
    let tan_half = (35f64.to_radians() * 0.5).tan();
    let (mut interior_worst, mut edge_worst, mut interior_n, mut edge_n, mut peak) = (0f64, 0f64, 0, 0, 0f64);
    let mut reference = vec![0f64; (W * H) as usize];
    let mut edge = vec![false; (W * H) as usize];
    for y in 0..H {
        for x in 0..W {
            let (mut sum, mut hits) = (0f64, 0);
            for j in 0..SUB {
                for i in 0..SUB {
                    let fx = x as f64 + (i as f64 + 0.5) / SUB as f64;
                    let fy = y as f64 + (j as f64 + 0.5) / SUB as f64;
                    if let Some(l) = radiance(fx, fy, eye, fwd, right, up, tan_half) {
                        sum += l;
                        hits += 1;
                    }
                }
            }
            let k = (y * W + x) as usize;
            reference[k] = sum / (SUB * SUB) as f64;
            edge[k] = hits != 0 && hits != SUB * SUB;
            peak = peak.max(reference[k]);
        }
    }
    let mut sum_abs = 0f64;
    for k in 0..reference.len() {
        let got = img[k].x as f64;
        let err = (got - reference[k]).abs() / peak;
        sum_abs += err;
        if edge[k] {
            edge_n += 1;
            edge_worst = edge_worst.max(err);
        } else {
            interior_n += 1;
            interior_worst = interior_worst.max(err);
        }
    }
    let mean = sum_abs / reference.len() as f64;
    record(
        "analytic_lambert_sphere",
        json!({"pixels": reference.len(), "spp": 256, "interior_pixels": interior_n, "silhouette_pixels": edge_n,
               "interior_max_error_rel_peak": interior_worst, "silhouette_max_error_rel_peak": edge_worst,
               "mean_error_rel_peak": mean, "nonfinite_samples": c.nonfinite_samples}),
    );
    assert_eq!(c.nonfinite_samples, 0);
    // Interior pixels: the integrand is smooth (a kink at the terminator), 256 R2 samples.
    assert!(interior_worst < 1e-3, "interior pixel off by {interior_worst} of peak");
    // Silhouette pixels: coverage of a curved edge by 256 quasi-random samples.
    assert!(edge_worst < 1.5e-2, "silhouette pixel off by {edge_worst} of peak");
    assert!(mean < 2.5e-4, "mean error {mean} of peak");
}
