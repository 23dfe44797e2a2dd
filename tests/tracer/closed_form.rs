//! Radiance against closed-form values: Lambert under a point and a directional light (read
//! back from EXR), and the Blinn-Phong specular peak's position and value.

use super::support::{render, scene_from, scratch};
use glam::{DVec3, Vec3};
use glint::image_io::{load_linear_image, save_image};
use glint::math::sampling::PixelSampler;
use std::f64::consts::PI;

/// A unit sphere at the origin seen head-on through a narrow field of view.
fn lambert_scene(light: &str) -> String {
    format!(
        r#"
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
vfov_deg = 1.0
[render]
width = 21
height = 21
spp = 16
max_depth = 0
[[materials]]
name = "m"
albedo = [0.5, 0.25, 0.8]
[[objects]]
kind = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "m"
{light}
"#
    )
}

/// The centre pixel as rendered, written to EXR and read back, and the box-filtered closed
/// form: the mean of `radiance_at` (an f64 formula for a hit point and normal on the unit
/// sphere) over the exact sample positions of that pixel.
fn centre_pixel_via_exr(text: &str, name: &str, radiance_at: &dyn Fn(DVec3, DVec3) -> DVec3) -> (Vec3, DVec3) {
    let dir = scratch("closed_form");
    let scene = scene_from(text, &dir);
    let sampler = PixelSampler::new(scene.settings.seed, 10, 10);
    let mut truth = DVec3::ZERO;
    for i in 0..scene.settings.spp {
        let (u, v) = sampler.pixel_offset(i);
        let ray = scene.camera.generate_ray(10.0 + u, 10.0 + v, (0.5, 0.5));
        let (o, d) = (ray.o.as_dvec3(), ray.d.as_dvec3().normalize());
        // Nearest root of |o + t d| = 1 outside, or the far root from inside.
        let b = o.dot(d);
        let disc = b * b - (o.length_squared() - 1.0);
        assert!(disc > 0.0, "the centre pixel must see the sphere");
        let t = if o.length() > 1.0 {
            -b - disc.sqrt()
        } else {
            -b + disc.sqrt()
        };
        let p = o + t * d;
        let n = if o.length() > 1.0 {
            p.normalize()
        } else {
            -p.normalize()
        };
        truth += radiance_at(p, n);
    }
    truth /= scene.settings.spp as f64;
    let img = render(&scene, 2);
    let path = dir.join(format!("{name}.exr"));
    save_image(&path, &img, 21, 21, 0.0).expect("write exr");
    let (w, h, px) = load_linear_image(&path).expect("read exr");
    assert_eq!((w, h), (21, 21));
    (px[10 * 21 + 10], truth)
}

const ALBEDO: DVec3 = DVec3::new(0.5, 0.25, 0.8);

/// Lambert radiance at p with unit normal n from a point light: albedo/pi * I * cos / r^2.
fn point_lambert(p: DVec3, n: DVec3, light: DVec3, intensity: DVec3) -> DVec3 {
    let to = light - p;
    let cos = n.dot(to.normalize()).max(0.0);
    ALBEDO / PI * intensity * cos / to.length_squared()
}

fn assert_rel(got: Vec3, want: DVec3, tol: f64) {
    for k in 0..3 {
        let (g, w) = (got[k] as f64, want[k]);
        assert!(
            (g - w).abs() <= tol * w.abs(),
            "channel {k}: got {g}, want {w} (rel err {:e})",
            (g - w).abs() / w
        );
    }
}

#[test]
fn lambert_point_light_matches_albedo_over_pi_i_cos_over_r2() {
    let light = "[[lights]]\nkind = \"point\"\nposition = [0.0, 0.0, 3.0]\nintensity = 40.0\ncolor = [1.0, 0.5, 2.0]";
    let intensity = DVec3::new(40.0, 20.0, 80.0);
    let (got, want) = centre_pixel_via_exr(&lambert_scene(light), "point", &|p, n| {
        point_lambert(p, n, DVec3::new(0.0, 0.0, 3.0), intensity)
    });
    assert_rel(got, want, 1e-4);
    // The pixel sees the top of the sphere: close to the point value at (0,0,1), r = 2.
    assert_rel(got, ALBEDO / PI * intensity / 4.0, 1e-4);
}

#[test]
fn lambert_point_light_at_an_angle() {
    // Light at 60 degrees from the centre pixel's normal, 3 units from the hit point.
    let (s, c) = (60f64.to_radians().sin(), 60f64.to_radians().cos());
    let lp = DVec3::new(0.0, 0.0, 1.0) + 3.0 * DVec3::new(s, 0.0, c);
    let light = format!(
        "[[lights]]\nkind = \"point\"\nposition = [{}, {}, {}]\nintensity = 9.0",
        lp.x, lp.y, lp.z
    );
    let (got, want) = centre_pixel_via_exr(&lambert_scene(&light), "point_angle", &|p, n| {
        point_lambert(p, n, lp, DVec3::splat(9.0))
    });
    assert_rel(got, want, 1e-4);
    // The point value at the pixel centre differs by the footprint's first-order term.
    assert_rel(got, ALBEDO / PI * 9.0 * c / 9.0, 2e-3);
}

#[test]
fn lambert_directional_light_matches_albedo_over_pi_e_cos() {
    let (s, c) = (50f64.to_radians().sin(), 50f64.to_radians().cos());
    let light = format!(
        "[[lights]]\nkind = \"directional\"\ndirection = [{}, 0.0, {}]\nintensity = 3.0",
        -s, -c
    );
    let wi = DVec3::new(s, 0.0, c);
    let (got, want) = centre_pixel_via_exr(&lambert_scene(&light), "directional", &|_, n| {
        ALBEDO / PI * 3.0 * n.dot(wi).max(0.0)
    });
    assert_rel(got, want, 1e-4);
    assert_rel(got, ALBEDO / PI * 3.0 * c, 2e-3);
}

#[test]
fn surfaces_are_two_sided_and_background_lights_nothing() {
    // Camera and light inside the sphere: the inner surface faces the viewer and is lit as
    // any surface, and the white background (seen by nothing here) adds nothing.
    let light = "[[lights]]\nkind = \"point\"\nposition = [0.0, 0.0, 0.0]\nintensity = 10.0";
    let text = lambert_scene(light)
        .replace("position = [0.0, 0.0, 5.0]", "position = [0.0, 0.0, -0.5]")
        .replace("look_at = [0.0, 0.0, 0.0]", "look_at = [0.0, 0.0, 1.0]")
        .replace("max_depth = 0", "max_depth = 0\nbackground = [1.0, 1.0, 1.0]");
    let (got, want) = centre_pixel_via_exr(&text, "inside_light", &|p, n| {
        point_lambert(p, n, DVec3::ZERO, DVec3::splat(10.0))
    });
    assert_rel(got, want, 1e-4);
    // Inner surface near (0,0,1), one unit from the light, normal toward it.
    assert_rel(got, ALBEDO / PI * 10.0, 1e-4);
}

/// The Blinn-Phong test setup: image size, camera, light and material.
#[derive(Clone, Copy)]
struct SpecularSetup {
    w: f64,
    h: f64,
    fov_deg: f64,
    cam: DVec3,
    light: DVec3,
    intensity: f64,
    spec: f64,
    s: f64,
}

/// Exact radiance of the Blinn-Phong sphere (albedo 0) at the pixel centre (x, y), in f64.
fn blinn_phong_truth(x: f64, y: f64, k: &SpecularSetup) -> f64 {
    let SpecularSetup {
        w,
        h,
        fov_deg,
        cam,
        light,
        intensity,
        spec,
        s,
    } = *k;
    let tan = (fov_deg.to_radians() * 0.5).tan();
    let sx = (2.0 * x / w - 1.0) * tan * (w / h);
    let sy = (1.0 - 2.0 * y / h) * tan;
    let fwd = (DVec3::ZERO - cam).normalize();
    let right = fwd.cross(DVec3::Y).normalize();
    let up = right.cross(fwd);
    let d = (fwd + sx * right + sy * up).normalize();
    let b = cam.dot(d);
    let disc = b * b - (cam.length_squared() - 1.0);
    if disc < 0.0 {
        return 0.0;
    }
    let t = -b - disc.sqrt();
    let p = cam + t * d;
    let n = p.normalize();
    let wo = -d;
    let to_l = light - p;
    let wi = to_l.normalize();
    let cos = n.dot(wi);
    if cos <= 0.0 {
        return 0.0;
    }
    let hv = (wo + wi).normalize();
    spec * (s + 8.0) / (8.0 * PI) * n.dot(hv).max(0.0).powf(s) * intensity * cos / to_l.length_squared()
}

#[test]
fn blinn_phong_specular_peak_position_and_value() {
    let (w, h, fov) = (161usize, 121usize, 30.0);
    let cam = DVec3::new(0.0, 0.0, 6.0);
    let light = DVec3::new(4.0, 3.0, 5.0);
    let (intensity, spec, s) = (50.0, 0.7, 60.0);
    let text = format!(
        r#"
[camera]
position = [0.0, 0.0, 6.0]
look_at = [0.0, 0.0, 0.0]
vfov_deg = {fov}
[render]
width = {w}
height = {h}
spp = 64
max_depth = 0
[[materials]]
name = "m"
kind = "blinn_phong"
albedo = [0.0, 0.0, 0.0]
specular = [{spec}, {spec}, {spec}]
shininess = {s}
[[lights]]
kind = "point"
position = [{}, {}, {}]
intensity = {intensity}
[[objects]]
kind = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "m"
"#,
        light.x, light.y, light.z
    );
    let img = render(&scene_from(&text, &scratch("closed_form")), 2);
    let argmax = |f: &dyn Fn(usize) -> f64| (0..w * h).max_by(|&a, &b| f(a).total_cmp(&f(b))).expect("pixels");
    let got = argmax(&|i| img[i].x as f64);
    let setup = SpecularSetup {
        w: w as f64,
        h: h as f64,
        fov_deg: fov,
        cam,
        light,
        intensity,
        spec,
        s,
    };
    let truth_at = |i: usize| blinn_phong_truth((i % w) as f64 + 0.5, (i / w) as f64 + 0.5, &setup);
    let want = argmax(&truth_at);
    let (gx, gy, wx, wy) = (got % w, got / w, want % w, want / w);
    assert!(
        gx.abs_diff(wx) <= 1 && gy.abs_diff(wy) <= 1,
        "peak at ({gx},{gy}), formula says ({wx},{wy})"
    );
    // The peak pixel's box-filtered value is within 1% of the formula at its centre (the lobe
    // is nearly flat at its maximum).
    let (g, t) = (img[want].x as f64, truth_at(want));
    assert!((g - t).abs() < 0.01 * t, "peak value {g} vs formula {t}");
    // The peak lies up and to the right of centre, toward the light.
    assert!(wx > w / 2 && wy < h / 2);
}

/// Without lights or emitters a surface shows only what it reflects: a half-mirror sphere
/// against a uniform background is exactly half the background wherever it is seen (its
/// diffuse half gathers nothing), and the background shows as it is elsewhere.
#[test]
fn without_lights_only_reflections_and_the_background_show() {
    let background = Vec3::new(0.25, 0.5, 1.0);
    let text = r#"
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
vfov_deg = 30.0
[render]
width = 24
height = 24
spp = 4
max_depth = 2
background = [0.25, 0.5, 1.0]
[[materials]]
name = "half_mirror"
albedo = [0.9, 0.6, 0.3]
reflectivity = 0.5
[[objects]]
kind = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "half_mirror"
"#;
    let scene = scene_from(text, &scratch("closed_form_unlit"));
    assert!(scene.lights.is_empty() && scene.emitters.is_empty());
    let img = render(&scene, 2);
    // The centre pixels see only the sphere (it spans about 9 of the 24 pixels each way),
    // the corners only the background.
    for (x, y) in [(11, 11), (12, 12), (10, 13)] {
        assert_eq!(img[y * 24 + x], background * 0.5, "pixel ({x}, {y})");
    }
    for (x, y) in [(0, 0), (23, 0), (0, 23), (23, 23)] {
        assert_eq!(img[y * 24 + x], background, "pixel ({x}, {y})");
    }
}
