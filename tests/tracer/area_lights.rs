//! Soft shadows from area lights against analytic values: the unoccluded irradiance of a
//! sphere light (exactly a point light's wherever it is above the horizon) and of a quad light
//! (quadrature of the form factor), the penumbra of a straight edge under a sphere light
//! (disk-coverage profile, width `2 R h / (H - h)`), and radius 0 giving the point light's bits.

use glam::DVec3;
use glint::scene::Scene;
use glint::tracer::render::{RenderOptions, render_image};
use std::f64::consts::PI;

fn build(text: &str) -> Scene {
    let assets = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    Scene::from_toml_str(text, "area.toml".as_ref(), &assets).unwrap_or_else(|e| panic!("{e}"))
}

fn render(s: &Scene) -> Vec<glam::Vec3> {
    render_image(s, &RenderOptions::default(), &|_| {}).film.linear_image()
}

/// A white Lambert floor (albedo 1) seen from straight above through a narrow view, with
/// `light` and optional extra objects.
fn floor_scene(light: &str, extra: &str, size: u32, spp: u32, half_width: f64) -> String {
    let vfov = 2.0 * (half_width / 10.0).atan().to_degrees();
    format!(
        r#"
[camera]
position = [0.0, 10.0, 0.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
vfov_deg = {vfov}
[render]
width = {size}
height = {size}
spp = {spp}
max_depth = 0
[[materials]]
name = "white"
albedo = [1.0, 1.0, 1.0]
[[objects]]
kind = "mesh"
path = "floor.obj"
material = "white"
scale = [40.0, 1.0, 40.0]
{light}
{extra}
"#
    )
}

#[test]
fn sphere_light_irradiance_equals_the_point_light_formula() {
    // Radius 1 at height 3 and 2 to the side: cos(theta) = 3 / sqrt(13), E = I cos / d^2.
    let light = "[[lights]]\nkind = \"sphere\"\nposition = [2.0, 3.0, 0.0]\nradius = 1.0\nintensity = 50.0";
    let s = build(&floor_scene(light, "", 5, 1024, 0.01));
    let img = render(&s);
    let d2 = 13.0f64;
    let want = 1.0 / PI * 50.0 * (3.0 / d2.sqrt()) / d2;
    let got = img[12].x as f64;
    eprintln!("sphere light: radiance {got:.6}, closed form {want:.6}");
    assert!((got - want).abs() < 0.003 * want, "got {got}, want {want}");
}

#[test]
fn radius_zero_sphere_light_is_the_point_light_bit_for_bit() {
    let point = "[[lights]]\nkind = \"point\"\nposition = [0.5, 3.0, 0.2]\nintensity = 20.0";
    let sphere = "[[lights]]\nkind = \"sphere\"\nposition = [0.5, 3.0, 0.2]\nradius = 0.0\nintensity = 20.0";
    let blocker = "[[objects]]\nkind = \"sphere\"\ncenter = [0.0, 1.0, 0.0]\nradius = 0.4\nmaterial = \"white\"";
    let a = render(&build(&floor_scene(point, blocker, 32, 2, 2.0)));
    let b = render(&build(&floor_scene(sphere, blocker, 32, 2, 2.0)));
    assert_eq!(a, b);
}

#[test]
fn quad_light_irradiance_matches_the_form_factor() {
    // A 1 x 0.5 quad facing down at height 2, centred 0.5 off the shaded point.
    let light = "[[lights]]\nkind = \"quad\"\nposition = [0.5, 2.0, 0.0]\nedge_u = [1.0, 0.0, 0.0]\nedge_v = [0.0, 0.0, 0.5]\nintensity = 30.0";
    let s = build(&floor_scene(light, "", 5, 1024, 0.01));
    let got = render(&s)[12].x as f64;
    // E = integral over the quad of L cos_s cos_l / d^2 dA with L = I / A (midpoint rule).
    let (n, area) = (400, 0.5);
    let radiance = 30.0 / area;
    let mut e = 0.0;
    for i in 0..n {
        for j in 0..n {
            let x = DVec3::new(
                0.5 + ((i as f64 + 0.5) / n as f64 - 0.5),
                2.0,
                ((j as f64 + 0.5) / n as f64 - 0.5) * 0.5,
            );
            let d2 = x.length_squared();
            let cos = x.y / d2.sqrt();
            e += radiance * cos * cos / d2 * (area / (n * n) as f64);
        }
    }
    let want = e / PI;
    eprintln!("quad light: radiance {got:.6}, form factor {want:.6}");
    assert!((got - want).abs() < 0.003 * want, "got {got}, want {want}");
}

/// Fraction of a disk of radius 1 lying at signed offset > c from its centre.
fn disk_fraction_above(c: f64) -> f64 {
    let c = c.clamp(-1.0, 1.0);
    (c.acos() - c * (1.0 - c * c).sqrt()) / PI
}

#[test]
fn penumbra_of_a_straight_edge_matches_the_disk_coverage_profile() {
    let (big_h, h, r) = (4.0, 1.0, 0.3);
    // An occluding plate covering x < 0 at height h, one-sided quads are not geometry: use a
    // thin box mesh edge via a large floor quad turned into an occluder.
    let light =
        format!("[[lights]]\nkind = \"sphere\"\nposition = [0.0, {big_h}, 0.0]\nradius = {r}\nintensity = 40.0");
    let plate = format!(
        "[[objects]]\nkind = \"mesh\"\npath = \"floor.obj\"\nmaterial = \"white\"\nscale = [4.0, 1.0, 4.0]\ntranslate = [-2.0, {h}, 0.0]"
    );
    let half = 0.3;
    let size = 121u32;
    // The camera sits above the plate; look from below it instead: put the camera under the
    // plate's height, looking down at the floor.
    let text = floor_scene(&light, &plate, size, 512, half)
        .replace("position = [0.0, 10.0, 0.0]", "position = [0.0, 0.9, 0.0]");
    let vfov_fix = 2.0 * (half / 0.9f64).atan().to_degrees();
    let text = text.replacen(
        &format!("vfov_deg = {}", 2.0 * (half / 10.0f64).atan().to_degrees()),
        &format!("vfov_deg = {vfov_fix}"),
        1,
    );
    let shadowed = render(&build(&text));
    let open = render(&build(&text.replace(&plate, "")));
    let row = (size / 2) as usize;
    let width = 2.0 * r * h / (big_h - h);
    let (mut max_err, mut sum_err, mut count) = (0.0f64, 0.0, 0);
    for col in 0..size as usize {
        // World x of the pixel centre on the floor (camera at height 0.9, looking down, -z up
        // in the image, so +x is to the right).
        let x = ((col as f64 + 0.5) / size as f64 * 2.0 - 1.0) * half;
        let i = row * size as usize + col;
        let ratio = shadowed[i].x as f64 / open[i].x as f64;
        let c = -x * (big_h - h) / h / r;
        let want = disk_fraction_above(c);
        if x.abs() < width {
            let err = (ratio - want).abs();
            max_err = max_err.max(err);
            sum_err += err;
            count += 1;
        } else if x < -width {
            assert!(ratio < 1e-6, "umbra at x = {x} is lit: {ratio}");
        } else if x > width {
            assert!((ratio - 1.0).abs() < 1e-6, "fully lit region at x = {x}: {ratio}");
        }
    }
    let mean = sum_err / count as f64;
    eprintln!("penumbra width {width:.4}, {count} pixels across it: mean error {mean:.4}, max {max_err:.4}");
    assert!(count > 20, "the penumbra must span many pixels");
    assert!(mean < 0.01 && max_err < 0.04, "mean {mean}, max {max_err}");
}
