//! Diagnostic views (`[render] view`, `glint render --view NAME`) against known values on a
//! unit sphere seen head-on, and through the CLI.

use glam::Vec3;
use glint::scene::Scene;
use glint::tracer::render::{RenderOptions, render_image};
use glint::tracer::views::{View, depth_far, heat_ramp};

fn sphere_scene(view: &str) -> Scene {
    let text = format!(
        r#"
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
vfov_deg = 30.0
[render]
width = 33
height = 33
spp = 4
view = "{view}"
[[materials]]
name = "m"
kind = "blinn_phong"
albedo = [0.2, 0.4, 0.6]
reflectivity = 0.25
[[lights]]
kind = "point"
position = [0.0, 0.0, 5.0]
intensity = 10.0
[[objects]]
kind = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "m"
"#
    );
    Scene::from_toml_str(&text, "views.toml".as_ref(), ".".as_ref()).unwrap_or_else(|e| panic!("{e}"))
}

fn pixels(view: &str) -> (Scene, Vec<Vec3>) {
    let s = sphere_scene(view);
    let img = render_image(&s, &RenderOptions::default(), &|_| {}).film.linear_image();
    (s, img)
}

const CENTRE: usize = 16 * 33 + 16;

#[test]
fn normals_depth_albedo_and_cost_have_known_values() {
    let (_, n) = pixels("normals");
    assert!((n[CENTRE] - Vec3::new(0.5, 0.5, 1.0)).length() < 0.01, "{}", n[CENTRE]);
    assert_eq!(n[0], Vec3::ZERO, "a miss has no normal");
    let (_, g) = pixels("geometric_normals");
    assert!(
        (g[CENTRE] - n[CENTRE]).length() < 1e-3,
        "a sphere's shading normal is its geometric normal"
    );
    let (s, d) = pixels("depth");
    let far = depth_far(&s);
    assert!(
        (d[CENTRE].x - 4.0 / far).abs() < 1e-3,
        "depth {} vs {}",
        d[CENTRE].x,
        4.0 / far
    );
    assert_eq!(d[0], Vec3::ONE, "misses are at the far plane");
    let (_, a) = pixels("albedo");
    let want = Vec3::new(0.2, 0.4, 0.6) * 0.75 + Vec3::splat(0.25);
    assert!((a[CENTRE] - want).length() < 1e-5, "{}", a[CENTRE]);
    let (_, c) = pixels("cost");
    // The sphere pixels did some work; the ramp is blue at zero and moves toward green.
    assert_ne!(c[CENTRE], heat_ramp(0.0));
    assert!(c.iter().all(|p| p.is_finite()));
}

#[test]
fn every_view_renders_through_the_cli() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/test-scratch/views");
    std::fs::create_dir_all(&dir).expect("dir");
    for v in View::ALL {
        let out = dir.join(format!("{}.exr", v.name()));
        let status = std::process::Command::new(env!("CARGO_BIN_EXE_glint"))
            .args([
                "render",
                "scenes/default.toml",
                "--width",
                "48",
                "--height",
                "36",
                "--spp",
                "1",
                "--quiet",
            ])
            .args(["--view", v.name(), "-o"])
            .arg(&out)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .status()
            .expect("run glint");
        assert!(status.success(), "--view {}", v.name());
        let (w, h, px) = glint::image_io::load_linear_image(&out).expect("exr");
        assert_eq!((w, h), (48, 36));
        assert!(px.iter().all(|p| p.is_finite()));
    }
}
