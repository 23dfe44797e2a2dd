//! Self-intersection and acne across scale. One scene (a diffuse sphere, a mirror
//! sphere and a flat icosphere mesh resting on a floor, lit by a point light) is scaled by
//! 1e-6 .. 1e6 and moved up to 1e5 from the origin; the light's intensity scales with s^2 so
//! the radiance is scale invariant. Each image is compared with the unit-scale render:
//! - acne: pixels lit in the reference (away from edges) that come out less than half as
//!   bright (a shadow or reflection ray hit the surface it left);
//! - lost contact shadows: pixels in shadow in the reference that come out lit (a shadow ray
//!   started past the occluder, or the occluder was missed).

use super::common::{asset_dir, build_scene, f, icosphere, record, render, repo_assets, write_obj};
use glam::Vec3;
use serde_json::json;

const W: u32 = 128;
const H: u32 = 96;

fn scene_toml(s: f32, off: Vec3, floor_reflectivity: f32, ico: &str, floor: &str) -> String {
    let p = |x: f32, y: f32, z: f32| super::common::v3(Vec3::new(x, y, z) * s + off);
    format!(
        r#"
[camera]
position = {cam}
look_at = {look}
vfov_deg = 45.0
[render]
width = {W}
height = {H}
spp = 1
max_depth = 4
# A faint background, so that "exactly black" means a shadowed surface.
background = [0.0, 0.0, 0.001]
[[materials]]
name = "floor"
albedo = [0.8, 0.8, 0.8]
reflectivity = {floor_reflectivity:?}
[[materials]]
name = "diffuse"
albedo = [0.7, 0.3, 0.2]
[[materials]]
name = "mirror"
albedo = [0.0, 0.0, 0.0]
reflectivity = 0.9
[[lights]]
kind = "point"
position = {light}
color = [{sc}, {sc}, {sc}]
intensity = {li}
[[objects]]
kind = "mesh"
path = "{floor}"
material = "floor"
scale = [{fs}, {s1}, {fs}]
translate = {floor_t}
[[objects]]
kind = "sphere"
center = {c1}
radius = {r}
material = "diffuse"
[[objects]]
kind = "sphere"
center = {c2}
radius = {r}
material = "mirror"
[[objects]]
kind = "mesh"
path = "{ico}"
material = "diffuse"
scale = {r}
translate = {c3}
"#,
        cam = p(0.0, 2.2, 4.5),
        look = p(0.0, 0.3, 0.0),
        light = p(2.5, 4.0, 2.0),
        sc = f(s),
        li = f(40.0 * s),
        fs = f(8.0 * s),
        s1 = f(s),
        floor_t = p(0.0, 0.0, 0.0),
        c1 = p(-1.1, 0.5, 0.2),
        c2 = p(1.1, 0.5, 0.2),
        c3 = p(0.0, 0.5, -1.0),
        r = f(0.5 * s),
    )
}

fn lum(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

struct Cmp {
    acne: f64,
    lost_shadow: f64,
    lit: usize,
    shadow: usize,
    nonfinite: u64,
}

fn compare(reference: &[f32], test: &[f32]) -> Cmp {
    let max = reference.iter().copied().fold(0f32, f32::max);
    let at = |x: i32, y: i32| reference[(y.clamp(0, H as i32 - 1) * W as i32 + x.clamp(0, W as i32 - 1)) as usize];
    let (mut lit, mut acne, mut shadow, mut lost) = (0, 0, 0, 0);
    for y in 0..H as i32 {
        for x in 0..W as i32 {
            let r = at(x, y);
            let t = test[(y * W as i32 + x) as usize];
            // Edges (silhouettes, shadow boundaries) move by a fraction of a pixel when the
            // camera position rounds differently; judge only pixels whose neighbours agree.
            let interior =
                (-1..=1).all(|dy| (-1..=1).all(|dx| (at(x + dx, y + dy) - r).abs() <= 0.25 * r.max(1e-3 * max)));
            if r > 0.02 * max && interior {
                lit += 1;
                if t < 0.5 * r {
                    acne += 1;
                }
            }
            if r == 0.0 && interior {
                shadow += 1;
                if t > 0.02 * max {
                    lost += 1;
                }
            }
        }
    }
    Cmp {
        acne: acne as f64 / lit.max(1) as f64,
        lost_shadow: lost as f64 / shadow.max(1) as f64,
        lit,
        shadow,
        nonfinite: 0,
    }
}

/// Acne in the reference itself shows as isolated dark pixels: darker than half the median of
/// their eight neighbours, which all agree with each other.
fn speckles(img: &[f32]) -> usize {
    let mut n = 0;
    for y in 1..H as usize - 1 {
        for x in 1..W as usize - 1 {
            let mut nb: Vec<f32> = (0..9)
                .filter(|&k| k != 4)
                .map(|k| img[(y + k / 3 - 1) * W as usize + x + k % 3 - 1])
                .collect();
            nb.sort_by(f32::total_cmp);
            let med = nb[4];
            let agree = nb[0] > 0.75 * med && nb[7] < 1.25 * med;
            if med > 0.0 && agree && img[y * W as usize + x] < 0.5 * med {
                n += 1;
            }
        }
    }
    n
}

#[test]
fn acne_and_contact_shadows_across_scale() {
    let (p, t) = icosphere(2);
    let ico = write_obj("icosphere2.obj", &p, None, &t);
    let floor = repo_assets().join("floor.obj");
    let dir = asset_dir();
    let (ico, floor) = (ico.display().to_string(), floor.display().to_string());
    let offset_dir = Vec3::new(1.0, 0.3, -0.7).normalize();
    let render_lum = |s: f32, off: Vec3, refl: f32| {
        let scene = build_scene(&scene_toml(s, off, refl, &ico, &floor), &dir);
        let (img, c) = render(&scene);
        (img.iter().map(|&v| lum(v)).collect::<Vec<f32>>(), c.nonfinite_samples)
    };
    let mut rows = Vec::new();
    let (mut worst_acne, mut worst_lost) = (0f64, 0f64);
    let mut reference_speckles = 0;
    for refl in [0.0f32, 0.5] {
        let (reference, _) = render_lum(1.0, Vec3::ZERO, refl);
        let sp = speckles(&reference);
        reference_speckles += sp;
        for s in [1e-6f32, 1e-4, 1e-2, 1.0, 1e2, 1e4, 1e6] {
            // 1e5 from the origin where the scene is large enough to be represented there;
            // below, 1e3 scene sizes away (at 1e5, a 1e-2-sized scene is a few ulps wide).
            let dist = if s >= 100.0 { 1e5 } else { 1e3 * s };
            for off in [Vec3::ZERO, offset_dir * dist] {
                let (img, nonfinite) = render_lum(s, off, refl);
                let mut c = compare(&reference, &img);
                c.nonfinite = nonfinite;
                worst_acne = worst_acne.max(c.acne);
                worst_lost = worst_lost.max(c.lost_shadow);
                rows.push(
                    json!({"image": if refl > 0.0 { "reflection" } else { "shadow" }, "scale": s,
                    "offset": off.length(), "acne_fraction": c.acne, "lost_contact_shadow_fraction": c.lost_shadow,
                    "lit_pixels": c.lit, "shadow_pixels": c.shadow, "nonfinite_samples": c.nonfinite}),
                );
                assert_eq!(c.nonfinite, 0);
            }
        }
    }
    record(
        "acne_across_scale",
        json!({"reference_speckles": reference_speckles, "worst_acne_fraction": worst_acne, "worst_lost_contact_shadow_fraction": worst_lost, "renders": rows}),
    );
    assert_eq!(reference_speckles, 0, "the unit-scale reference has acne");
    assert_eq!(worst_acne, 0.0, "acne appeared at some scale");
    assert!(worst_lost <= 0.01, "contact shadows lost: {worst_lost}");
}
