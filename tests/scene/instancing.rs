//! Two-level geometry: meshes are built once as object-space BLAS, shared by every
//! object using them, and a transform edit rebuilds only the top level. Checked: the BLAS is
//! reused (same allocation) across a transform edit and the image equals a fresh build's bit
//! for bit; instanced copies count their triangles once in memory; and closest hits through
//! rotated, non-uniformly scaled and mirrored instances agree with brute force over the
//! world-space triangles. A hidden object (`visible = false`) places nothing: the image is
//! the scene's without it, bit for bit, emitters included.

use super::support::{root, scene_from, uniform_floats};
use glam::Vec3;
use glint::accel::triangle::{TriRay, intersect_triangle};
use glint::math::Ray;
use glint::scene::geometry::TraversalCost;
use glint::scene::{SceneBuilder, SceneSource};
use glint::scene_desc::parse_scene_str;
use glint::tracer::render::{RenderOptions, render_image};
use std::sync::Arc;

pub(super) fn scene_text(bunny_translate: [f32; 3]) -> String {
    let teapot = root().join("assets/teapot.obj");
    let bunny = root().join("assets/stanford-bunny.obj");
    format!(
        r#"
[camera]
position = [0.0, 1.5, 6.0]
look_at = [0.0, 0.5, 0.0]
[render]
width = 48
height = 32
spp = 2
[[materials]]
name = "m"
kind = "blinn_phong"
[[lights]]
kind = "point"
position = [2.0, 5.0, 4.0]
intensity = 40.0
[[objects]]
kind = "mesh"
path = "{teapot}"
material = "m"
shading = "smooth"
scale = 0.5
rotate_deg = [0.0, 30.0, 0.0]
[[objects]]
kind = "mesh"
path = "{bunny}"
material = "m"
scale = [8.0, 8.0, -8.0]
translate = {bunny_translate:?}
[[objects]]
kind = "mesh"
path = "{bunny}"
material = "m"
scale = 6.0
rotate_deg = [10.0, -40.0, 5.0]
translate = [-1.5, -0.2, 0.0]
"#,
        teapot = teapot.display(),
        bunny = bunny.display(),
    )
}

fn build(builder: &mut SceneBuilder, text: &str) -> glint::scene::Scene {
    let file = root().join("instancing.toml");
    let desc = parse_scene_str(text, &file).unwrap_or_else(|e| panic!("{e}"));
    let src = SceneSource::for_file(&file, Some(text.to_string()));
    builder.build(&desc, &src).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn a_transform_edit_reuses_every_mesh_bvh_and_renders_like_a_fresh_build() {
    let mut builder = SceneBuilder::default();
    let before = build(&mut builder, &scene_text([1.2, -0.3, 0.5]));
    let after_text = scene_text([1.0, -0.1, 0.9]);
    let after = build(&mut builder, &after_text);
    let (a, b) = (&before.geometry.instances, &after.geometry.instances);
    assert_eq!((a.len(), b.len()), (3, 3));
    for (x, y) in a.iter().zip(b) {
        assert!(
            Arc::ptr_eq(&x.blas, &y.blas),
            "the edit rebuilt object {}'s mesh BVH",
            x.object
        );
    }
    // Two objects use the bunny: one BLAS between them.
    assert!(Arc::ptr_eq(&b[1].blas, &b[2].blas));
    assert_ne!(a[1].bounds, b[1].bounds, "the edited instance moved");

    let fresh = build(&mut SceneBuilder::default(), &after_text);
    let opts = RenderOptions::default();
    let img = |s: &glint::scene::Scene| render_image(s, &opts, &|_| {}).film.linear_image();
    let (edited, fresh_img) = (img(&after), img(&fresh));
    assert!(
        edited
            .iter()
            .zip(&fresh_img)
            .all(|(x, y)| x.to_array().map(f32::to_bits) == y.to_array().map(f32::to_bits)),
        "an edited scene must render exactly like the same scene built from scratch"
    );
    assert!(
        edited.iter().any(|p| p.max_element() > 0.01),
        "the view shows the meshes"
    );
}

#[test]
fn instanced_copies_share_their_triangles_in_memory() {
    let s = scene_from(&scene_text([1.2, -0.3, 0.5]), &root());
    let g = &s.geometry;
    let bunny = g.instances[1].blas.triangle_count();
    let teapot = g.instances[0].blas.triangle_count();
    assert_eq!(g.triangle_count(), teapot + 2 * bunny);
    let one_bunny = g.instances[1].blas.memory_bytes();
    assert!(
        g.memory_bytes() < g.instances[0].blas.memory_bytes() + one_bunny * 3 / 2,
        "the second bunny must not count its triangles again"
    );
}

/// Closest hits through transformed instances (rotation, non-uniform and mirroring scale)
/// against brute force over every world-space triangle, in f64-checked f32: the same
/// triangle (up to rounding of the transformed vertices) at the same distance.
#[test]
fn instanced_hits_agree_with_brute_force_over_world_triangles() {
    let s = scene_from(&scene_text([1.2, -0.3, 0.5]), &root());
    let g = &s.geometry;
    let world = g.world_triangles();
    let (lo, hi) = (g.bounds.min, g.bounds.max);
    let mut next = uniform_floats(0x2545_f491_4f6c_dd1d);
    let (mut hits, mut misses, mut disagree) = (0, 0, 0);
    for _ in 0..3000 {
        // From outside the bounds toward a random point inside them.
        let target = lo + (hi - lo) * Vec3::new(next(), next(), next());
        let dir = Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5).normalize_or_zero();
        if dir == Vec3::ZERO {
            continue;
        }
        let o = target - dir * (hi - lo).length() * 2.0;
        let ray = Ray::new(o, dir);
        let ours = g.intersect(&ray, f32::INFINITY, &mut TraversalCost::default());
        let tr = TriRay::new(o, dir);
        let brute = world
            .iter()
            .filter_map(|p| intersect_triangle(&tr, p[0], p[1], p[2], f32::INFINITY).map(|h| h.t))
            .fold(f32::INFINITY, f32::min);
        match ours {
            Some(h) => {
                hits += 1;
                // Rounding of the transformed vertices moves surfaces by ~1e-6 relative.
                if (h.t - brute).abs() > 1e-4 * brute.max(1.0) {
                    disagree += 1;
                }
            }
            None if brute.is_finite() => disagree += 1,
            None => misses += 1,
        }
    }
    assert!(
        hits > 500 && misses > 100,
        "{hits} hits, {misses} misses: rays must test both"
    );
    // Only rays grazing an edge (within vertex rounding of it) may see a different answer.
    assert!(
        disagree <= 3,
        "{disagree} of {} rays disagree with brute force",
        hits + misses
    );
}

#[test]
fn a_hidden_object_renders_as_if_it_were_not_in_the_file() {
    let teapot = root().join("assets/teapot.obj");
    let text = |teapot_visible: &str, with_lamp: bool| {
        let lamp = if with_lamp {
            format!(
                "[[objects]]\nkind = \"sphere\"\nmaterial = \"lamp\"\ncenter = [1.5, 1.5, 0.0]\nradius = 0.3\n{teapot_visible}\n"
            )
        } else {
            String::new()
        };
        format!(
            r#"
[camera]
position = [0.0, 1.5, 6.0]
look_at = [0.0, 0.5, 0.0]
[render]
width = 48
height = 32
spp = 2
[[materials]]
name = "m"
[[materials]]
name = "lamp"
emission = [4.0, 4.0, 4.0]
[[lights]]
kind = "point"
position = [2.0, 5.0, 4.0]
intensity = 40.0
[[objects]]
kind = "mesh"
path = "{}"
material = "m"
{teapot_visible}
[[objects]]
kind = "sphere"
material = "m"
center = [0.0, -100.0, 0.0]
radius = 100.0
{lamp}"#,
            teapot.display()
        )
    };
    let dir = root();
    let render = |t: &str| super::support::render(&scene_from(t, &dir), 1);
    // Hidden teapot and hidden emissive lamp: the floor alone, lit by the point light.
    let hidden = scene_from(&text("visible = false", true), &dir);
    assert_eq!(hidden.triangle_count(), 0);
    assert!(hidden.emitters.is_empty(), "a hidden emitter lights nothing");
    let floor_only = text("", false).replace(
        &format!(
            "[[objects]]\nkind = \"mesh\"\npath = \"{}\"\nmaterial = \"m\"\n",
            teapot.display()
        ),
        "",
    );
    assert_eq!(super::support::render(&hidden, 1), render(&floor_only));
    // Shown again, it is the plain scene.
    assert_eq!(render(&text("visible = true", true)), render(&text("", true)));
    assert_ne!(render(&text("", true)), render(&floor_only));
}

/// A camera edit moves the camera of the last built scene (`SceneBuilder::with_camera`)
/// instead of building anew: the same image bits as a full build of the moved camera, for a
/// small move and for one that turns and zooms; a move that takes the camera to another
/// local origin is handed back to a full build.
#[test]
fn a_camera_edit_renders_like_a_full_build_of_the_moved_camera() {
    let text = scene_text([1.2, -0.3, 0.5]);
    let file = root().join("instancing.toml");
    let desc = parse_scene_str(&text, &file).unwrap_or_else(|e| panic!("{e}"));
    let src = SceneSource::for_file(&file, Some(text.clone()));
    let mut builder = SceneBuilder::default();
    let prev = builder.build(&desc, &src).unwrap_or_else(|e| panic!("{e}"));
    let opts = RenderOptions {
        threads: 2,
        ..RenderOptions::default()
    };
    let bits = |s: &glint::scene::Scene| {
        let img = render_image(s, &opts, &|_| {}).film.linear_image();
        img.iter().map(|p| p.to_array().map(f32::to_bits)).collect::<Vec<_>>()
    };
    for (shift, fov) in [([0.05, 0.0, 0.0], 0.0), ([-0.8, 0.4, 1.5], 9.0)] {
        let mut moved = desc.clone();
        for (p, d) in moved.camera.position.iter_mut().zip(shift) {
            *p += d;
        }
        moved.camera.vfov_deg += fov;
        let fast = builder
            .with_camera((&prev, &desc, &src), &moved, &src)
            .expect("same local origin")
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(
            Arc::ptr_eq(&fast.geometry, &prev.geometry),
            "nothing but the camera is rebuilt"
        );
        let full = SceneBuilder::default()
            .build(&moved, &src)
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(fast.camera, full.camera);
        assert!(bits(&fast) == bits(&full), "camera moved by {shift:?}: images differ");
    }
    // Far away, the local origin moves and every position of the scene with it.
    let mut far = desc.clone();
    far.camera.position[0] += 1e7;
    far.camera.look_at[0] += 1e7;
    assert!(builder.with_camera((&prev, &desc, &src), &far, &src).is_none());
    // Anything else changed since `prev` was built: build anew.
    let mut recoloured = desc.clone();
    recoloured.materials[0].albedo = [0.9, 0.1, 0.1];
    recoloured.camera.vfov_deg += 1.0;
    assert!(builder.with_camera((&prev, &desc, &src), &recoloured, &src).is_none());
    let mut resized = desc.clone();
    resized.render.width += 16;
    assert!(builder.with_camera((&prev, &desc, &src), &resized, &src).is_none());
    // A camera the builder refuses is the same error either way.
    let mut broken = desc.clone();
    broken.camera.look_at = broken.camera.position;
    let err = builder
        .with_camera((&prev, &desc, &src), &broken, &src)
        .expect("checked")
        .err();
    assert!(err.is_some_and(|e| e.to_string().contains("camera.look_at")));
}

/// Untransformed meshes are walked through one merged BVH (`geometry::Merged`): on the Cornell
/// room (five meshes, all untransformed, one a glass ball's neighbour) closest hits and
/// shadow-ray answers equal brute force over every triangle exactly, and equal the walk of
/// the same meshes one by one (`SceneBuilder::disable_instance_merge`), triangle ids included
/// wherever the closest distance is not a tie.
#[test]
fn merged_untransformed_meshes_hit_what_brute_force_hits() {
    let file = root().join("scenes/cornell_emissive.toml");
    let (desc, src) = SceneSource::read(&file).unwrap_or_else(|e| panic!("{e}"));
    let merged = SceneBuilder::default()
        .build(&desc, &src)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut b = SceneBuilder::default();
    b.disable_instance_merge = true;
    let one_by_one = b.build(&desc, &src).unwrap_or_else(|e| panic!("{e}"));
    let g = &merged.geometry;
    assert!((0..g.instances.len()).all(|k| g.is_merged(k)), "every mesh is merged");
    let world = g.world_triangles();
    let (lo, hi) = (g.bounds.min, g.bounds.max);
    let mut next = uniform_floats(0x9e37_79b9_7f4a_7c15);
    let (mut hits, mut blocked, mut ties) = (0, 0, 0);
    for _ in 0..4000 {
        // From a random point inside the room in a random direction: most rays hit a wall.
        let o = lo + (hi - lo) * Vec3::new(next(), next(), next()) * 0.98 + (hi - lo) * 0.01;
        let dir = Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5).normalize_or_zero();
        if dir == Vec3::ZERO {
            continue;
        }
        let ray = Ray::new(o, dir);
        let cost = &mut TraversalCost::default();
        let tr = TriRay::new(o, dir);
        let ts: Vec<f32> = world
            .iter()
            .filter_map(|p| intersect_triangle(&tr, p[0], p[1], p[2], f32::INFINITY).map(|h| h.t))
            .collect();
        let brute = ts.iter().copied().fold(f32::INFINITY, f32::min);
        // Two triangles at the closest distance (the block's base lies on the floor).
        let tie = ts.iter().filter(|&&t| t == brute).count() > 1;
        ties += usize::from(tie);
        // Triangles only: the glass ball is a sphere, tested the same way on both paths.
        let mut mesh_hit = |s: &glint::scene::Scene| {
            s.geometry
                .intersect(&ray, f32::INFINITY, cost)
                .filter(|h| matches!(h.prim, glint::scene::PrimRef::Triangle(_)))
        };
        let (ours, theirs) = (mesh_hit(&merged), mesh_hit(&one_by_one));
        if let Some(h) = ours {
            hits += 1;
            assert_eq!(h.t, brute, "closest distance");
        }
        assert_eq!(ours.map(|h| h.t.to_bits()), theirs.map(|h| h.t.to_bits()));
        if let (Some(a), Some(b), false) = (ours, theirs, tie) {
            assert_eq!(a.prim, b.prim);
            assert_eq!((a.b1.to_bits(), a.b2.to_bits()), (b.b1.to_bits(), b.b2.to_bits()));
        }
        let half = if brute.is_finite() { brute * 0.5 } else { 1.0 };
        let occluded = g.occluded(&ray, half);
        assert_eq!(occluded, one_by_one.geometry.occluded(&ray, half));
        blocked += usize::from(g.occluded(&ray, brute * 1.01));
    }
    assert!(hits > 3000 && blocked > 3000, "{hits} hits, {blocked} blocked");
    assert!(ties < 200, "{ties} ties");
}
