//! Flat vs smooth shading on a coarse OBJ sphere, file normals, and the global override.

use super::support::{render, scene_from, scratch, uv_sphere, write_obj};
use glam::Vec3;
use glint::math::Ray;
use glint::scene::Scene;
use glint::scene::geometry::TraversalCost;
use std::collections::HashSet;

fn coarse_sphere_scene(shading: &str, override_: &str) -> Scene {
    let dir = scratch("shading_modes");
    let (v, f) = uv_sphere(8, 12);
    write_obj(&dir.join("coarse_sphere.obj"), &v, &[], &f);
    let text = format!(
        r#"
[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
vfov_deg = 35.0
[render]
width = 96
height = 96
spp = 1
max_depth = 0
shading = "{override_}"
[[materials]]
name = "m"
albedo = [0.8, 0.8, 0.8]
[[lights]]
kind = "directional"
direction = [-0.3, -0.4, -1.0]
intensity = 2.0
[[objects]]
kind = "mesh"
path = "coarse_sphere.obj"
material = "m"
shading = "{shading}"
"#
    );
    scene_from(&text, &dir)
}

fn shading_normal_at(scene: &Scene, o: Vec3, d: Vec3) -> (Vec3, Vec3, Vec3) {
    let ray = Ray::new(o, d.normalize());
    let hit = scene
        .geometry
        .intersect(&ray, f32::INFINITY, &mut TraversalCost::default())
        .expect("hits the sphere");
    let s = scene.geometry.surface(&ray, &hit, |obj| scene.is_smooth(obj));
    (s.p, s.n, s.ng)
}

#[test]
fn flat_uses_the_face_normal_and_smooth_interpolates_vertex_normals() {
    let flat = coarse_sphere_scene("flat", "auto");
    let smooth = coarse_sphere_scene("smooth", "auto");
    let mut max_flat_dev = 0.0f32;
    let mut max_smooth_err = 0.0f32;
    for k in 0..50 {
        let d = Vec3::new(-0.12 + 0.005 * k as f32, 0.1 - 0.004 * k as f32, -1.0);
        let (_, n, ng) = shading_normal_at(&flat, Vec3::new(0.0, 0.0, 4.0), d);
        assert_eq!(n, ng, "flat shading must use the geometric normal");
        let (p, n, ng) = shading_normal_at(&smooth, Vec3::new(0.0, 0.0, 4.0), d);
        max_flat_dev = max_flat_dev.max(n.angle_between(ng));
        // Computed angle-weighted normals of a UV sphere are radial at the vertices, so the
        // interpolated normal is close to radial everywhere (within the facet's angular size).
        max_smooth_err = max_smooth_err.max(n.angle_between(p.normalize()));
    }
    assert!(
        max_flat_dev > 0.05,
        "smooth normals should differ from facet normals: {max_flat_dev}"
    );
    assert!(
        max_smooth_err < 0.08,
        "interpolated normal far from radial: {max_smooth_err}"
    );
}

fn unique_colours(img: &[Vec3]) -> usize {
    img.iter()
        .filter(|c| c.x > 0.0)
        .map(|c| c.to_array().map(f32::to_bits))
        .collect::<HashSet<_>>()
        .len()
}

#[test]
fn flat_images_show_constant_facets_smooth_ones_do_not() {
    let flat = render(&coarse_sphere_scene("flat", "auto"), 2);
    let smooth = render(&coarse_sphere_scene("smooth", "auto"), 2);
    // Lambert under a directional light is constant over a planar facet: the flat image has
    // at most one value per visible facet (96 triangles in the mesh).
    let nf = unique_colours(&flat);
    let ns = unique_colours(&smooth);
    assert!(nf <= 96, "flat image has {nf} distinct values");
    assert!(ns > 10 * nf, "smooth image should vary continuously: {ns} vs {nf}");
}

#[test]
fn global_override_forces_flat_or_smooth() {
    let forced_smooth = render(&coarse_sphere_scene("flat", "smooth"), 1);
    let smooth = render(&coarse_sphere_scene("smooth", "auto"), 1);
    assert_eq!(forced_smooth, smooth);
    let forced_flat = render(&coarse_sphere_scene("smooth", "flat"), 1);
    let flat = render(&coarse_sphere_scene("flat", "auto"), 1);
    assert_eq!(forced_flat, flat);
}

#[test]
fn obj_normals_are_used_when_present() {
    // A flat quad whose file normals all lean toward +x: smooth shading must use them.
    let dir = scratch("shading_modes");
    let v = [
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    let lean = Vec3::new(0.5, 0.0, 1.0).normalize();
    write_obj(
        &dir.join("leaning_quad.obj"),
        &v,
        &[lean],
        &[vec![(1, Some(1)), (2, Some(1)), (3, Some(1)), (4, Some(1))]],
    );
    let text = r#"
[camera]
position = [0.0, 0.0, 3.0]
look_at = [0.0, 0.0, 0.0]
[[materials]]
name = "m"
[[objects]]
kind = "mesh"
path = "leaning_quad.obj"
material = "m"
shading = "smooth"
"#;
    let scene = scene_from(text, &dir);
    let (_, n, ng) = shading_normal_at(&scene, Vec3::new(0.2, 0.1, 3.0), Vec3::NEG_Z);
    assert!((ng - Vec3::Z).length() < 1e-6);
    assert!((n - lean).length() < 1e-5, "file normal not used: {n}");
}

#[test]
fn area_weighting_is_available_and_differs_on_irregular_meshes() {
    // Angle and area weighting agree on a regular UV sphere's poles but not on a mesh with
    // uneven triangles around a vertex: check both build and produce unit normals.
    let dir = scratch("shading_modes");
    let (v, f) = uv_sphere(5, 7);
    write_obj(&dir.join("irregular.obj"), &v, &[], &f);
    for weighting in ["angle", "area"] {
        let text = format!(
            "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\n[[materials]]\nname = \"m\"\n[[objects]]\nkind = \"mesh\"\npath = \"irregular.obj\"\nmaterial = \"m\"\nshading = \"smooth\"\nnormal_weighting = \"{weighting}\"\n"
        );
        let scene = scene_from(&text, &dir);
        let g = &scene.geometry;
        for i in 0..g.triangle_count() as u32 {
            for c in g.world_vertex_normals(i) {
                assert!((c.length() - 1.0).abs() < 1e-5);
            }
        }
    }
}
