//! Degenerate and hostile geometry. Zero-area triangles, duplicate vertices, NaN and
//! Inf coordinates, zero-length and NaN normals in the OBJ; rays with zero, NaN or infinite
//! directions; an empty scene; a camera inside objects. No panic, no NaN in any pixel, and a
//! warning for what was dropped.

use super::common::{asset_dir, build_scene, icosphere_obj, record, render};
use glam::Vec3;
use glint::accel::sphere::intersect_sphere;
use glint::accel::triangle::{TriRay, intersect_triangle};
use glint::math::Ray;
use glint::scene::geometry::TraversalCost;
use glint::tracer::{RayCounters, Tracer};
use serde_json::json;

const HOSTILE_OBJ: &str = "\
# hostile mesh: a good quad, then everything that can go wrong
v -1 0 -1
v 1 0 -1
v 1 0 1
v -1 0 1
v 0 0 0
v 0.5 0 0.5
v 0.25 0 0.25
v nan 0 0
v 0 inf 0
v 1 0 1
vn 0 1 0
vn 0 0 0
vn nan 0 0
vn 0 -1 0
f 1//1 4//1 3//1
f 1//1 3//1 2//1
# zero area (collinear) and repeated-index triangles
f 5//1 6//1 7//1
f 5//1 5//1 6//1
# NaN and Inf corners
f 8//1 2//1 3//1
f 9//1 2//1 3//1
# duplicate vertex (10 == 3) and zero-length / NaN / flipped normals
f 1//2 10//3 2//4
";

fn hostile_scene(camera: &str, objects: &str) -> glint::scene::Scene {
    let dir = asset_dir();
    super::common::write_asset("hostile.obj", HOSTILE_OBJ);
    let toml = format!(
        r#"
{camera}
[render]
width = 48
height = 36
spp = 2
max_depth = 6
background = [0.1, 0.1, 0.1]
[[materials]]
name = "m"
albedo = [0.7, 0.7, 0.7]
reflectivity = 0.2
[[materials]]
name = "glass"
albedo = [0.0, 0.0, 0.0]
transparency = 1.0
[[lights]]
kind = "point"
position = [0.5, 3.0, 1.0]
intensity = 20.0
{objects}
"#
    );
    build_scene(&toml, &dir)
}

const CAM: &str = "[camera]\nposition = [0.3, 2.0, 3.0]\nlook_at = [0.0, 0.0, 0.0]\n";

#[test]
fn hostile_meshes_render_clean_with_warnings() {
    let mesh = "[[objects]]\nkind = \"mesh\"\npath = \"hostile.obj\"\nmaterial = \"m\"\nshading = \"smooth\"\n";
    let scene = hostile_scene(CAM, mesh);
    let (img, c) = render(&scene);
    let nan_pixels = img.iter().filter(|p| !p.is_finite()).count();
    let lit = img.iter().filter(|p| p.x > 0.15).count();
    let warned_nonfinite = scene.warnings.iter().any(|w| w.contains("NaN") || w.contains("finite"));
    record(
        "degenerate_mesh",
        json!({"triangles_kept": scene.triangle_count(), "warnings": scene.warnings, "nan_pixels": nan_pixels,
               "nonfinite_samples": c.nonfinite_samples, "lit_pixels": lit}),
    );
    assert_eq!(nan_pixels, 0);
    assert_eq!(c.nonfinite_samples, 0);
    assert!(lit > 100, "the good quad is not rendered");
    assert!(
        warned_nonfinite,
        "no warning about the NaN/Inf vertices: {:?}",
        scene.warnings
    );
}

#[test]
fn hostile_rays_do_not_panic_or_hit() {
    let ico = icosphere_obj(2);
    let objects = format!(
        "[[objects]]\nkind = \"mesh\"\npath = \"{}\"\nmaterial = \"m\"\n[[objects]]\nkind = \"sphere\"\ncenter = [2.0, 0.0, 0.0]\nradius = 0.5\nmaterial = \"glass\"\n",
        ico.display()
    );
    let scene = hostile_scene(CAM, &objects);
    let g = &scene.geometry;
    let tracer = Tracer::new(&scene);
    let bad = [
        Vec3::ZERO,
        Vec3::NAN,
        Vec3::new(f32::NAN, 0.0, -1.0),
        Vec3::new(0.0, f32::INFINITY, 0.0),
        Vec3::new(f32::NEG_INFINITY, 1.0, 0.0),
        Vec3::new(1e-45, 0.0, 0.0),
    ];
    let origins = [
        Vec3::ZERO,
        Vec3::new(0.0, 0.0, 3.0),
        Vec3::NAN,
        Vec3::splat(f32::INFINITY),
    ];
    let (mut hits, mut nonfinite, mut tri_bad, mut sphere_bad) = (0, 0, 0, 0);
    for &o in &origins {
        for &d in &bad {
            let ray = Ray::new(o, d);
            let mut cost = TraversalCost::default();
            if g.intersect(&ray, f32::INFINITY, &mut cost)
                .is_some_and(|h| !h.t.is_finite())
            {
                hits += 1;
            }
            let _ = g.occluded(&ray, f32::INFINITY);
            let mut c = RayCounters::default();
            let l = tracer.radiance(&ray, 0, Vec3::ONE, &mut c);
            if !l.is_finite() {
                nonfinite += 1;
            }
            // The primitive tests on their own, too.
            let t = TriRay::new(o, d);
            let (a, b, c) = (Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::Y);
            if intersect_triangle(&t, a, b, c, 1e30)
                .is_some_and(|h| !(h.t.is_finite() && h.b0.is_finite() && h.b1.is_finite() && h.b2.is_finite()))
            {
                tri_bad += 1;
            }
            if intersect_sphere(o, d, Vec3::ZERO, 1.0, f32::INFINITY).is_some_and(|t| !t.is_finite()) {
                sphere_bad += 1;
            }
        }
    }
    record(
        "hostile_rays",
        json!({"rays": origins.len() * bad.len(), "scene_nonfinite_hits": hits, "triangle_nonfinite_hits": tri_bad,
               "sphere_nonfinite_hits": sphere_bad, "nonfinite_radiance": nonfinite}),
    );
    assert_eq!(
        hits + tri_bad + sphere_bad,
        0,
        "a NaN/zero ray reported a hit with a non-finite distance"
    );
    assert_eq!(nonfinite, 0);
}

#[test]
fn empty_scenes_and_cameras_inside_objects() {
    let ico = icosphere_obj(2);
    let cases = [
        ("empty", CAM.to_string(), String::new()),
        (
            "inside_sphere",
            "[camera]\nposition = [0.0, 0.0, 0.0]\nlook_at = [0.0, 0.0, -1.0]\n".to_string(),
            "[[objects]]\nkind = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\nmaterial = \"m\"\n".to_string(),
        ),
        (
            "inside_glass_sphere",
            "[camera]\nposition = [0.1, 0.0, 0.0]\nlook_at = [0.0, 0.0, -1.0]\n".to_string(),
            "[[objects]]\nkind = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\nmaterial = \"glass\"\n"
                .to_string(),
        ),
        (
            "inside_mesh",
            "[camera]\nposition = [0.0, 0.1, 0.0]\nlook_at = [0.0, 0.0, -1.0]\nvfov_deg = 120.0\n".to_string(),
            format!(
                "[[objects]]\nkind = \"mesh\"\npath = \"{}\"\nmaterial = \"m\"\nshading = \"smooth\"\n",
                ico.display()
            ),
        ),
        (
            "on_surface",
            "[camera]\nposition = [0.0, 0.0, 1.0]\nlook_at = [0.0, 0.0, 0.0]\n".to_string(),
            "[[objects]]\nkind = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\nmaterial = \"m\"\n".to_string(),
        ),
    ];
    let mut rows = serde_json::Map::new();
    let mut bad = 0;
    for (name, cam, objects) in cases {
        let scene = hostile_scene(&cam, &objects);
        let (img, c) = render(&scene);
        let nan = img.iter().filter(|p| !p.is_finite()).count() as u64 + c.nonfinite_samples;
        bad += nan;
        rows.insert(name.into(), json!({"nonfinite": nan, "rays": c.total_rays()}));
        if name == "empty" {
            assert!(
                img.iter().all(|p| *p == Vec3::splat(0.1)),
                "an empty scene shows the background"
            );
        }
    }
    record("empty_and_inside", serde_json::Value::Object(rows));
    assert_eq!(bad, 0);
}
