//! Packet traversal through the geometry (`Geometry::intersect_packet`): every ray of a
//! packet gets the hit `Geometry::intersect` gives it alone (the same distance bits; the same
//! triangle and barycentrics unless two triangles are hit at exactly the same distance), on
//! merged untransformed meshes with spheres (the emissive Cornell box), on rotated, mirrored
//! and non-uniformly scaled instances, and on more instances than are tested one by one (the
//! packet is then traced ray by ray). Packets: the camera's 8x8 pixel blocks, packets of
//! scattered rays, which straddle axis planes and so go ray by ray, and for the any-hit query
//! (`Geometry::occluded_packet`) the shadow rays from each block's hits toward one point.

use super::support::{root, scene_from, uniform_floats};
use glam::Vec3;
use glint::math::Ray;
use glint::scene::Scene;
use glint::scene::geometry::{Hit, TraversalCost};

/// The instancing scene (a rotated teapot, a mirrored and a rotated bunny) with a sphere and
/// `extra` more teapots.
fn mesh_objects(extra: usize) -> String {
    let teapot = root().join("assets/teapot.obj");
    let mut s = super::instancing::scene_text([1.2, -0.3, 0.5]);
    s += "[[objects]]\nkind = \"sphere\"\ncenter = [0.0, 0.3, 1.5]\nradius = 0.3\nmaterial = \"m\"\n";
    for k in 0..extra {
        s += &format!(
            "[[objects]]\nkind = \"mesh\"\npath = \"{}\"\nmaterial = \"m\"\nscale = 0.4\nrotate_deg = [0.0, {}.0, 0.0]\ntranslate = [{}, 0.0, -1.0]\n",
            teapot.display(),
            30 * k,
            k as f32 * 1.2 - 2.5
        );
    }
    s
}

/// Compares one packet's answers with each ray's own; returns (hits, ties on another triangle).
fn check_packet(s: &Scene, rays: &[Ray], tag: &str) -> (usize, usize) {
    let g = &s.geometry;
    let mut got: Vec<Option<Hit>> = vec![None; rays.len()];
    g.intersect_packet(rays, f32::INFINITY, &mut TraversalCost::default(), &mut got);
    let (mut hits, mut ties) = (0, 0);
    for (i, (r, p)) in rays.iter().zip(&got).enumerate() {
        let alone = g.intersect(r, f32::INFINITY, &mut TraversalCost::default());
        assert_eq!(
            alone.map(|h| h.t.to_bits()),
            p.map(|h| h.t.to_bits()),
            "{tag}: ray {i} ({r:?})"
        );
        if let (Some(a), Some(b)) = (alone, p) {
            hits += 1;
            if a.prim == b.prim {
                assert_eq!(
                    (a.b1.to_bits(), a.b2.to_bits()),
                    (b.b1.to_bits(), b.b2.to_bits()),
                    "{tag}: ray {i}"
                );
            } else {
                ties += 1;
            }
        }
    }
    (hits, ties)
}

/// The camera's rays over a 96x64 image, 8x8 pixel blocks a packet.
fn camera_blocks(s: &Scene) -> Vec<Vec<Ray>> {
    let cam = s.camera.with_resolution(96, 64);
    let mut packets = Vec::new();
    for by in (0..64).step_by(8) {
        for bx in (0..96).step_by(8) {
            packets.push(
                (0..64)
                    .map(|k| {
                        let (x, y) = ((bx + k % 8) as f32 + 0.5, (by + k / 8) as f32 + 0.5);
                        cam.generate_ray(x, y, (0.5, 0.5))
                    })
                    .collect(),
            );
        }
    }
    packets
}

fn scattered(s: &Scene, seed: u64, count: usize) -> Vec<Vec<Ray>> {
    let (lo, hi) = (s.geometry.bounds.min, s.geometry.bounds.max);
    let mut next = uniform_floats(seed);
    (0..count)
        .map(|k| {
            let len = 1 + k % 64;
            let from = lo + (hi - lo) * Vec3::new(next(), next(), next()) * 1.4 - (hi - lo) * 0.2;
            (0..len)
                .map(|_| {
                    let to = lo + (hi - lo) * Vec3::new(next(), next(), next());
                    let o = from + Vec3::new(next(), next(), next()) * 0.05;
                    Ray::new(o, (to - o).normalize_or(Vec3::Y))
                })
                .collect()
        })
        .collect()
}

/// Shadow rays from each camera block's hits toward a point above the scene (offset off the
/// surface as the tracer does, limited short of the point), one packet per block: the
/// packet's answers against each ray's own. Returns (rays, blocked).
fn check_shadow_packets(s: &Scene, tag: &str) -> (usize, usize) {
    let g = &s.geometry;
    let (lo, hi) = (g.bounds.min, g.bounds.max);
    let light = (lo + hi) * 0.5 + Vec3::new(0.3, 0.6, 0.4) * (hi - lo);
    let (mut rays_total, mut blocked_total) = (0, 0);
    for (k, block) in camera_blocks(s).iter().enumerate() {
        let mut hits = vec![None; block.len()];
        g.intersect_packet(block, f32::INFINITY, &mut TraversalCost::default(), &mut hits);
        let (rays, t_max): (Vec<Ray>, Vec<f32>) = block
            .iter()
            .zip(&hits)
            .filter_map(|(r, h)| {
                let sh = g.surface(r, &(*h)?, |_| false);
                let to = light - sh.p;
                let ng = if sh.ng.dot(to) < 0.0 { -sh.ng } else { sh.ng };
                let o = glint::math::float::offset_ray_origin(sh.p, sh.p_error, ng, to);
                let d = (light - o).normalize();
                Some((Ray::new(o, d), (light - o).length() * 0.999))
            })
            .unzip();
        if rays.is_empty() {
            continue;
        }
        let mut blocked = vec![false; rays.len()];
        g.occluded_packet(&rays, &t_max, &mut blocked);
        for (i, (r, &t)) in rays.iter().zip(&t_max).enumerate() {
            assert_eq!(
                blocked[i],
                g.occluded(r, t),
                "{tag} block {k}: shadow ray {i} ({r:?}, t_max {t})"
            );
        }
        rays_total += rays.len();
        blocked_total += blocked.iter().filter(|&&b| b).count();
    }
    (rays_total, blocked_total)
}

fn check_scene(s: &Scene, tag: &str) {
    let (rays, blocked) = check_shadow_packets(s, tag);
    assert!(
        rays > 500 && blocked > 0 && blocked < rays,
        "{tag}: {blocked} of {rays} shadow rays blocked"
    );
    let (mut hits, mut ties, mut rays) = (0, 0, 0);
    for (i, p) in camera_blocks(s)
        .iter()
        .chain(&scattered(s, 0x51ed_270b_a7c1_33e9, 60))
        .enumerate()
    {
        let (h, t) = check_packet(s, p, &format!("{tag} packet {i}"));
        (hits, ties, rays) = (hits + h, ties + t, rays + p.len());
    }
    assert!(
        hits > rays / 8,
        "{tag}: only {hits} of {rays} rays hit: the views miss the scene"
    );
    // Pixel centres land exactly on the diagonals of the Cornell box's wall quads now and
    // then; which of the two triangles a tie goes to depends on the order leaves are tested.
    assert!(
        ties * 200 <= hits,
        "{tag}: {ties} of {hits} hits on another triangle at the same distance"
    );
}

#[test]
fn packets_on_merged_meshes_and_a_sphere_hit_what_each_ray_hits_alone() {
    let s = Scene::load(&root().join("scenes/cornell_emissive.toml")).unwrap_or_else(|e| panic!("{e}"));
    assert!(!s.geometry.spheres.is_empty() && s.geometry.instances.len() >= 2);
    check_scene(&s, "cornell_emissive");
}

#[test]
fn packets_on_transformed_instances_hit_what_each_ray_hits_alone() {
    let s = scene_from(&mesh_objects(0), &root());
    assert_eq!(s.geometry.instances.len(), 3);
    check_scene(&s, "three instances");
}

#[test]
fn packets_over_more_instances_than_are_tested_one_by_one_go_ray_by_ray_and_agree() {
    let s = scene_from(&mesh_objects(3), &root());
    assert!(s.geometry.instances.len() > glint::scene::geometry::LINEAR_INSTANCES);
    check_scene(&s, "six instances");
}
