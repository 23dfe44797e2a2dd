//! Coordinates far from the origin. One scene (a smooth teapot, a glass and a mirror sphere
//! on a floor, a point light and a soft sphere light) is moved to survey coordinates, as CAD,
//! GIS and scanned models sit, and rendered again; the image must match the original's.
//! Two ways of being far away:
//! - `scene`: the camera, the lights, the spheres and the objects' `translate` carry the
//!   offset (the scene file is at survey coordinates, the meshes are not);
//! - `file`: the teapot's OBJ itself holds world coordinates at the offset (a scanned model),
//!   placed without a transform.
//!
//! A pixel is "off" when a channel differs by more than 5% of the larger value (plus 0.002,
//! so that near-black noise does not count). The same renders with the builder's local origin
//! turned off show what it fixes (f32 positions straight from the file).

use super::common::{asset_dir, record, render, repo_assets, write_asset};
use glam::{DVec3, Vec3};
use glint::scene::{Scene, SceneBuilder, SceneSource};
use glint::scene_desc::parse_scene_str;
use serde_json::json;
use std::path::Path;

const W: u32 = 192;
const H: u32 = 144;

/// A TOML number with every bit of the f64 (`{:?}` prints the shortest exact form).
fn num(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') {
        s
    } else {
        format!("{s}.0")
    }
}

fn at(p: DVec3) -> String {
    format!("[{}, {}, {}]", num(p.x), num(p.y), num(p.z))
}

/// The teapot as the scene places it (scale 0.45, turned -30 degrees about y, moved to
/// z = -0.6), plus `offset`, computed in f64 and written with every digit.
fn placed_teapot_obj(offset: DVec3) -> String {
    let src = std::fs::read_to_string(repo_assets().join("teapot.obj")).expect("assets/teapot.obj");
    let (s, c) = ((-30f64).to_radians().sin(), (-30f64).to_radians().cos());
    let mut out = String::new();
    for line in src.lines() {
        let mut w = line.split_whitespace();
        if w.next() == Some("v") {
            let p: Vec<f64> = w.take(3).map(|x| x.parse().expect("teapot vertex")).collect();
            let q = DVec3::new(p[0], p[1], p[2]) * 0.45;
            let q = DVec3::new(c * q.x + s * q.z, q.y, -s * q.x + c * q.z) + DVec3::new(0.0, 0.0, -0.6) + offset;
            out += &format!("v {} {} {}\n", num(q.x), num(q.y), num(q.z));
        } else {
            out += line;
            out.push('\n');
        }
    }
    out
}

/// The scene moved by `offset`; `teapot_file` is the teapot OBJ to place (already at the offset
/// when `in_file`, so it gets no transform).
fn scene_toml(offset: DVec3, teapot_file: &str, in_file: bool) -> String {
    let p = |x: f64, y: f64, z: f64| at(DVec3::new(x, y, z) + offset);
    let floor = repo_assets().join("floor.obj").display().to_string();
    let teapot_transform = if in_file {
        String::new()
    } else {
        format!(
            "translate = {}\nrotate_deg = [0.0, -30.0, 0.0]\nscale = 0.45\n",
            p(0.0, 0.0, -0.6)
        )
    };
    format!(
        r#"
[camera]
position = {cam}
look_at = {look}
vfov_deg = 38.0
[render]
width = {W}
height = {H}
spp = 2
max_depth = 6
background = [0.18, 0.22, 0.3]
[[materials]]
name = "floor"
kind = "blinn_phong"
albedo = [0.4, 0.4, 0.37]
specular = [0.08, 0.08, 0.08]
shininess = 24.0
reflectivity = 0.1
[[materials]]
name = "glass"
albedo = [0.0, 0.0, 0.0]
transparency = 1.0
[[materials]]
name = "mirror"
albedo = [0.9, 0.9, 0.9]
reflectivity = 0.9
[[materials]]
name = "porcelain"
kind = "blinn_phong"
albedo = [0.8, 0.25, 0.12]
specular = [0.5, 0.5, 0.5]
shininess = 120.0
[[lights]]
kind = "point"
position = {key}
intensity = 90.0
[[lights]]
kind = "sphere"
position = {fill}
radius = 0.6
intensity = 20.0
[[objects]]
kind = "mesh"
path = "{floor}"
material = "floor"
scale = [20.0, 1.0, 20.0]
translate = {floor_at}
[[objects]]
kind = "mesh"
path = "{teapot_file}"
material = "porcelain"
shading = "smooth"
{teapot_transform}
[[objects]]
kind = "sphere"
center = {glass}
radius = 0.7
material = "glass"
[[objects]]
kind = "sphere"
center = {mirror}
radius = 0.85
material = "mirror"
"#,
        cam = p(0.0, 2.4, 7.0),
        look = p(0.0, 0.8, 0.0),
        key = p(3.0, 6.0, 4.0),
        fill = p(-4.0, 3.0, 2.0),
        floor_at = p(0.0, 0.0, 0.0),
        glass = p(1.75, 0.7, 1.0),
        mirror = p(-1.9, 0.85, 0.3),
    )
}

/// The fraction of pixels with a channel more than 5% (+0.002) off the reference.
fn fraction_off(reference: &[Vec3], test: &[Vec3]) -> f64 {
    let off = reference
        .iter()
        .zip(test)
        .filter(|(a, b)| (**a - **b).abs().cmpgt(a.max(**b) * 0.05 + Vec3::splat(0.002)).any())
        .count();
    off as f64 / reference.len() as f64
}

fn build(toml: &str, dir: &Path, local_origin: bool) -> Scene {
    let file = dir.join("far_origin.toml");
    let desc = parse_scene_str(toml, &file).expect("scene parses");
    let mut builder = SceneBuilder::default();
    builder.disable_local_origin = !local_origin;
    builder
        .build(&desc, &SceneSource::for_file(&file, Some(toml.to_string())))
        .expect("scene builds")
}

#[test]
fn far_from_origin_renders_like_the_original() {
    let dir = asset_dir();
    let teapot = repo_assets().join("teapot.obj").display().to_string();
    let offsets = [
        ("survey", DVec3::new(148376.0, 1234.0, -223423.0)),
        ("5e6", DVec3::splat(5e6)),
    ];
    let render_at = |offset: DVec3, in_file: bool, local_origin: bool| {
        let teapot = if in_file {
            let name = format!("teapot_at_{}_{}_{}.obj", offset.x, offset.y, offset.z);
            write_asset(&name, &placed_teapot_obj(offset)).display().to_string()
        } else {
            teapot.clone()
        };
        let scene = build(&scene_toml(offset, &teapot, in_file), &dir, local_origin);
        let (img, counters) = render(&scene);
        assert_eq!(counters.nonfinite_samples, 0);
        img
    };
    let mut rows = Vec::new();
    let (mut worst, mut best_without) = (0f64, 1f64);
    for in_file in [false, true] {
        let reference = render_at(DVec3::ZERO, in_file, true);
        assert_eq!(
            reference,
            render_at(DVec3::ZERO, in_file, false),
            "at the origin, the local origin is zero"
        );
        for &(name, offset) in &offsets {
            let frac = fraction_off(&reference, &render_at(offset, in_file, true));
            let without = fraction_off(&reference, &render_at(offset, in_file, false));
            worst = worst.max(frac);
            best_without = best_without.min(without);
            rows.push(json!({"offset": name, "where": if in_file { "file" } else { "scene" },
                "pixels_off_5pct": frac, "without_local_origin": without}));
        }
    }
    record(
        "far_origin",
        json!({"size": [W, H], "worst_pixels_off_5pct": worst, "best_without_local_origin": best_without, "renders": rows}),
    );
    assert!(
        worst <= 0.002,
        "far from the origin, {:.2}% of pixels are more than 5% off",
        worst * 100.0
    );
    assert!(
        best_without > 0.01,
        "the scene does not show f32's limits without the local origin"
    );
}
