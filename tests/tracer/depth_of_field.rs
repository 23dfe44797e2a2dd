//! Thin-lens depth of field against the thin-lens formula: a point in the focal plane stays
//! sharp; elsewhere (in front of and behind the focal plane) its image is convolved with a disk of radius
//! `A |1 - f/z| / (2 f tan(vfov/2)) * height` pixels (aperture radius A, focus distance f,
//! depth z). The disk's radius R is measured through second moments: blurring by a uniform
//! disk adds R^2/4 to the image's variance along each axis.

use glint::scene::Scene;
use glint::tracer::render::{RenderOptions, render_image};

const SIZE: u32 = 161;
const VFOV: f64 = 20.0;
const FOCUS: f64 = 5.0;
const APERTURE: f64 = 0.05;

fn scene(depth: f64, aperture: f64) -> Scene {
    let text = format!(
        r#"
[camera]
position = [0.0, 0.0, 0.0]
look_at = [0.0, 0.0, -1.0]
vfov_deg = {VFOV}
aperture_radius = {aperture}
focus_distance = {FOCUS}
[render]
width = {SIZE}
height = {SIZE}
spp = 256
max_depth = 0
[[materials]]
name = "white"
albedo = [1.0, 1.0, 1.0]
[[lights]]
kind = "directional"
direction = [0.0, 0.0, -1.0]
intensity = 3.0
[[objects]]
kind = "sphere"
center = [0.0, 0.0, {}]
radius = {}
material = "white"
"#,
        -depth,
        0.012 * depth
    );
    Scene::from_toml_str(&text, "dof.toml".as_ref(), ".".as_ref()).unwrap_or_else(|e| panic!("{e}"))
}

/// Intensity-weighted variance of the image along x and y, in pixels^2, and the total.
fn moments(depth: f64, aperture: f64) -> (f64, f64, f64) {
    let s = scene(depth, aperture);
    let img = render_image(&s, &RenderOptions::default(), &|_| {}).film.linear_image();
    let (mut w, mut mx, mut my) = (0.0, 0.0, 0.0);
    for (i, c) in img.iter().enumerate() {
        let v = c.x as f64;
        let (x, y) = ((i as u32 % SIZE) as f64 + 0.5, (i as u32 / SIZE) as f64 + 0.5);
        w += v;
        mx += v * x;
        my += v * y;
    }
    let (mx, my) = (mx / w, my / w);
    let (mut vx, mut vy) = (0.0, 0.0);
    for (i, c) in img.iter().enumerate() {
        let v = c.x as f64;
        let (x, y) = ((i as u32 % SIZE) as f64 + 0.5, (i as u32 / SIZE) as f64 + 0.5);
        vx += v * (x - mx) * (x - mx);
        vy += v * (y - my) * (y - my);
    }
    (vx / w, vy / w, w)
}

fn expected_blur_radius_px(depth: f64) -> f64 {
    APERTURE * (1.0 - FOCUS / depth).abs() / (2.0 * FOCUS * (VFOV.to_radians() * 0.5).tan()) * SIZE as f64
}

#[test]
fn out_of_focus_blur_matches_the_thin_lens_formula() {
    for depth in [2.0, 3.0, 20.0] {
        let (px, py, _) = moments(depth, 0.0);
        let (lx, ly, _) = moments(depth, APERTURE);
        let want = expected_blur_radius_px(depth);
        for (axis, pin, lens) in [("x", px, lx), ("y", py, ly)] {
            let got = 2.0 * (lens - pin).max(0.0).sqrt();
            eprintln!("depth {depth} axis {axis}: measured blur radius {got:.3} px, thin-lens formula {want:.3} px");
            assert!(
                (got - want).abs() < 0.04 * want,
                "depth {depth}, axis {axis}: blur radius {got:.3} px, thin lens says {want:.3} px"
            );
        }
    }
}

#[test]
fn the_focal_plane_stays_sharp_and_energy_is_kept() {
    let (px, py, pw) = moments(FOCUS, 0.0);
    let (lx, ly, lw) = moments(FOCUS, APERTURE);
    // In focus the lens adds no blur: the variance matches the pinhole's to 2%.
    assert!(
        (lx - px).abs() < 0.02 * px && (ly - py).abs() < 0.02 * py,
        "pinhole ({px}, {py}) vs lens ({lx}, {ly})"
    );
    // Blurring redistributes light; it neither adds nor removes it.
    let (_, _, bp) = moments(2.0, 0.0);
    let (_, _, bl) = moments(2.0, APERTURE);
    assert!(
        (lw - pw).abs() < 0.01 * pw && (bl - bp).abs() < 0.01 * bp,
        "energy {pw} {lw}, {bp} {bl}"
    );
}
