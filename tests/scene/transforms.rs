//! A transformed mesh renders like the same mesh pre-transformed in the file: scale, then
//! rotate about x, y, z (degrees), then translate; normals by the inverse transpose.

use super::support::{render, scene_from, scratch, uv_sphere, write_obj};
use glam::{DMat3, DVec3, Vec3};

const SCALE: [f64; 3] = [1.5, 0.7, 1.2];
const ROTATE: [f64; 3] = [20.0, 35.0, -15.0];
const TRANSLATE: [f64; 3] = [0.3, -0.2, 0.1];

/// The documented transform, written independently of the library (f64, explicit matrices).
fn linear() -> DMat3 {
    let rx = |a: f64| {
        DMat3::from_cols(
            DVec3::X,
            DVec3::new(0.0, a.cos(), a.sin()),
            DVec3::new(0.0, -a.sin(), a.cos()),
        )
    };
    let ry = |a: f64| {
        DMat3::from_cols(
            DVec3::new(a.cos(), 0.0, -a.sin()),
            DVec3::Y,
            DVec3::new(a.sin(), 0.0, a.cos()),
        )
    };
    let rz = |a: f64| {
        DMat3::from_cols(
            DVec3::new(a.cos(), a.sin(), 0.0),
            DVec3::new(-a.sin(), a.cos(), 0.0),
            DVec3::Z,
        )
    };
    let [x, y, z] = ROTATE.map(f64::to_radians);
    rz(z) * ry(y) * rx(x) * DMat3::from_diagonal(DVec3::from(SCALE))
}

fn scene_text(path: &str, transformed: bool, shading: &str) -> String {
    let t = if transformed {
        format!("scale = {SCALE:?}\nrotate_deg = {ROTATE:?}\ntranslate = {TRANSLATE:?}\n")
    } else {
        String::new()
    };
    format!(
        r#"
[camera]
position = [0.5, 1.0, 5.0]
look_at = [0.2, -0.1, 0.0]
vfov_deg = 40.0
[render]
width = 120
height = 90
spp = 2
max_depth = 2
[[materials]]
name = "m"
kind = "blinn_phong"
albedo = [0.7, 0.5, 0.3]
specular = [0.3, 0.3, 0.3]
shininess = 30.0
[[lights]]
kind = "point"
position = [3.0, 4.0, 5.0]
intensity = 40.0
[[objects]]
kind = "mesh"
path = "{path}"
material = "m"
shading = "{shading}"
{t}"#
    )
}

fn compare(a: &[Vec3], b: &[Vec3]) -> (f32, usize) {
    let mut bad = 0;
    let mut max = 0.0f32;
    for (x, y) in a.iter().zip(b) {
        let d = (*x - *y).abs().max_element();
        if d > 1e-3 {
            bad += 1;
        }
        max = max.max(d);
    }
    (max, bad)
}

#[test]
fn transformed_mesh_matches_pre_transformed_file() {
    let dir = scratch("transforms");
    let (v, f) = uv_sphere(10, 14);
    let m = linear();
    let nm = m.inverse().transpose();
    let t = DVec3::from(TRANSLATE);
    // File normals (radial) so smooth shading compares like with like: computed normals of a
    // non-uniformly scaled mesh legitimately differ from transformed object-space normals.
    let normals: Vec<Vec3> = v.iter().map(|p| p.normalize()).collect();
    let faces_n: Vec<Vec<(usize, Option<usize>)>> = f
        .iter()
        .map(|face| face.iter().map(|&(i, _)| (i, Some(i))).collect())
        .collect();
    write_obj(&dir.join("object_space.obj"), &v, &normals, &faces_n);
    let world_v: Vec<Vec3> = v.iter().map(|p| (m * p.as_dvec3() + t).as_vec3()).collect();
    let world_n: Vec<Vec3> = normals
        .iter()
        .map(|n| (nm * n.as_dvec3()).normalize().as_vec3())
        .collect();
    write_obj(&dir.join("world_space.obj"), &world_v, &world_n, &faces_n);

    for shading in ["flat", "smooth"] {
        let a = render(&scene_from(&scene_text("object_space.obj", true, shading), &dir), 2);
        let b = render(&scene_from(&scene_text("world_space.obj", false, shading), &dir), 2);
        let (max, bad) = compare(&a, &b);
        // Only silhouette pixels may differ (vertex positions round differently in f32).
        assert!(
            bad * 200 <= a.len(),
            "{shading}: {bad} of {} pixels differ (max {max})",
            a.len()
        );
        let lit = a.iter().filter(|c| c.max_element() > 0.01).count();
        assert!(lit > a.len() / 10, "the mesh must cover the image: {lit} lit pixels");
    }
}

#[test]
fn sphere_objects_take_uniform_scale_and_refuse_non_uniform() {
    let dir = scratch("transforms");
    let base = "[camera]\nposition = [0.0, 0.0, 5.0]\nlook_at = [0.0, 0.0, 0.0]\n[[materials]]\nname = \"m\"\n[[objects]]\nkind = \"sphere\"\ncenter = [1.0, 0.0, 0.0]\nradius = 1.0\nmaterial = \"m\"\n";
    let s = scene_from(&format!("{base}scale = 2.0\ntranslate = [0.0, 1.0, 0.0]\n"), &dir);
    let sp = s.geometry.spheres[0];
    assert!((sp.center - Vec3::new(2.0, 1.0, 0.0)).length() < 1e-6 && (sp.radius - 2.0).abs() < 1e-6);
    let text = format!("{base}scale = [1.0, 2.0, 1.0]\n");
    let desc = glint::scene_desc::parse_scene_str(&text, std::path::Path::new("s.toml")).expect("parses");
    let src = glint::scene::SceneSource {
        file: "s.toml".into(),
        base_dir: dir.clone(),
        text: Some(text.clone()),
    };
    let err = glint::scene::SceneBuilder::default()
        .build(&desc, &src)
        .expect_err("non-uniform sphere");
    let msg = err.to_string();
    assert!(msg.contains("objects[0].scale") && msg.contains("uniform"), "{msg}");
}
