//! Rays from inside closed meshes must never escape, at the origin and far from it
//! (148376, 1234, -223423): random directions, rays aimed exactly at vertices, and rays aimed
//! at points on edges. A ray from inside must also hit the surface from its inside (ng . d > 0);
//! a first hit seen from outside means it slipped through a crack and hit another part.

use super::common::{Rng, build_scene, icosphere_obj, record, repo_assets};
use glam::{DVec3, Vec3};
use glint::math::Ray;
use glint::scene::Scene;
use glint::scene::geometry::TraversalCost;
use serde_json::json;
use std::path::Path;

const FAR: [f32; 3] = [148376.0, 1234.0, -223423.0];

fn mesh_scene(path: &Path, translate: [f32; 3], scale: f32) -> Scene {
    let toml = format!(
        r#"
[camera]
position = [0.0, 0.0, 10.0]
look_at = [0.0, 0.0, 0.0]
[[materials]]
name = "m"
[[objects]]
kind = "mesh"
path = "{}"
material = "m"
translate = [{:?}, {:?}, {:?}]
scale = {:?}
"#,
        path.display(),
        translate[0],
        translate[1],
        translate[2],
        scale
    );
    build_scene(&toml, path.parent().expect("dir"))
}

/// Interior points: from the centroids of well-shaped triangles, half way to the surface hit
/// by the inward normal (found by brute force in f64 over the world-space triangles).
fn interior_points(tris: &[[Vec3; 3]], count: usize, rng: &mut Rng) -> Vec<Vec3> {
    let mut out = Vec::new();
    let mut tries = 0;
    while out.len() < count && tries < count * 50 {
        tries += 1;
        let t = tris[(rng.next_u64() % tris.len() as u64) as usize].map(|v| v.as_dvec3());
        let n = (t[1] - t[0]).cross(t[2] - t[0]);
        if n.length() == 0.0 {
            continue;
        }
        let n = n.normalize();
        let c = (t[0] + t[1] + t[2]) / 3.0;
        let d = -n;
        let mut best = f64::INFINITY;
        for q in tris {
            let q = q.map(|v| v.as_dvec3());
            if let Some(s) = ray_tri_f64(c + d * 1e-9, d, q).filter(|&s| s > 1e-7 * (1.0 + c.abs().max_element())) {
                best = best.min(s);
            }
        }
        if best.is_finite() {
            let p = (c + d * best * 0.5).as_vec3();
            out.push(p);
        }
    }
    out
}

/// Moller-Trumbore in f64 (the reference is not the code under test).
fn ray_tri_f64(o: DVec3, d: DVec3, t: [DVec3; 3]) -> Option<f64> {
    let e1 = t[1] - t[0];
    let e2 = t[2] - t[0];
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-300 {
        return None;
    }
    let s = o - t[0];
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    if u < 0.0 || v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some(e2.dot(q) / det)
}

#[derive(Default)]
struct Tally {
    rays: u64,
    escaped: u64,
    wrong_side: u64,
    /// The first few escaping rays (origin, direction bits), to reproduce them.
    examples: Vec<String>,
}

fn shoot(scene: &Scene, tally: &mut Tally, o: Vec3, target: Vec3) {
    let d = (target - o).normalize_or_zero();
    if d == Vec3::ZERO || !d.is_finite() {
        return;
    }
    tally.rays += 1;
    let ray = Ray::new(o, d);
    let mut cost = TraversalCost::default();
    match scene.geometry.intersect(&ray, f32::INFINITY, &mut cost) {
        None => {
            tally.escaped += 1;
            if tally.examples.len() < 4 {
                tally.examples.push(format!(
                    "o={:?} d={:?} d_bits={:?}",
                    o,
                    d,
                    d.to_array().map(f32::to_bits)
                ));
            }
        }
        Some(hit) => {
            let si = scene.geometry.surface(&ray, &hit, |_| false);
            // On a vertex or an edge the ray touches several faces at once, and at a saddle
            // some of them face it: only a hit inside a face decides which side it came from.
            let b0 = 1.0 - hit.b1 - hit.b2;
            let on_edge = b0.min(hit.b1).min(hit.b2) < 1e-4;
            if si.ng.dot(d) <= 0.0 && !on_edge {
                tally.wrong_side += 1;
                if tally.examples.len() < 8 {
                    tally.examples.push(format!(
                        "from outside: o={o:?} d_bits={:?} t={} b=({b0}, {}, {})",
                        d.to_array().map(f32::to_bits),
                        hit.t,
                        hit.b1,
                        hit.b2
                    ));
                }
            }
        }
    }
}

/// Runs `rays_per_mesh` rays per configuration; returns per-configuration figures.
fn run(rays_per_mesh: u64, only: Option<&str>) -> (serde_json::Value, u64, u64) {
    let ico = icosphere_obj(4);
    let spot = repo_assets().join("spot.obj");
    let configs = [
        ("icosphere4_origin", &ico, [0.0; 3], 1.0f32),
        ("icosphere4_far", &ico, FAR, 1.0),
        ("spot_origin", &spot, [0.0; 3], 1.0),
        ("spot_far", &spot, FAR, 10.0),
    ];
    let mut rows = serde_json::Map::new();
    let (mut esc, mut wrong) = (0, 0);
    for (i, (name, path, tr, s)) in configs.iter().enumerate() {
        if only.is_some_and(|o| o != *name) {
            continue;
        }
        let scene = mesh_scene(path, *tr, *s);
        let g = &scene.geometry;
        let tris = g.world_triangles();
        let mut rng = Rng::new(100 + i as u64);
        let origins = interior_points(&tris, 32, &mut rng);
        assert!(!origins.is_empty(), "{name}: no interior points found");
        let mut t = Tally::default();
        let per_kind = rays_per_mesh / 3;
        let mut k = 0u64;
        while t.rays < rays_per_mesh {
            let o = origins[(k % origins.len() as u64) as usize];
            let tri = tris[(rng.next_u64() % tris.len() as u64) as usize];
            match (k / (per_kind / origins.len() as u64).max(1)) % 3 {
                0 => {
                    let target = o + rng.dir().as_vec3();
                    shoot(&scene, &mut t, o, target);
                }
                1 => shoot(&scene, &mut t, o, tri[(rng.next_u64() % 3) as usize]),
                _ => {
                    let e = (rng.next_u64() % 3) as usize;
                    let u = rng.f32();
                    let target = tri[e] + u * (tri[(e + 1) % 3] - tri[e]);
                    shoot(&scene, &mut t, o, target);
                }
            }
            k += 1;
        }
        esc += t.escaped;
        wrong += t.wrong_side;
        rows.insert(
            name.to_string(),
            json!({"triangles": tris.len(), "origins": origins.len(), "rays": t.rays,
                   "escaped": t.escaped, "hit_from_outside": t.wrong_side, "escaping_rays": t.examples}),
        );
    }
    (serde_json::Value::Object(rows), esc, wrong)
}

#[test]
fn closed_meshes_do_not_leak_quick() {
    let (rows, esc, wrong) = run(150_000, None);
    record(
        "watertight_quick",
        json!({"escaped": esc, "hit_from_outside": wrong, "meshes": rows}),
    );
    assert_eq!(esc, 0, "rays escaped a closed mesh");
    assert_eq!(wrong, 0, "rays slipped through a surface");
}

/// The full figure: 2.5 x 10^6 rays per configuration, 10^7 in all.
#[test]
#[ignore = "heavy: 10^7 rays; CI runs it with --include-ignored"]
fn closed_meshes_do_not_leak_1e7() {
    // STRESS_WATERTIGHT_RAYS overrides the rays per configuration (e.g. 25000000 for 10^8).
    let per_mesh = std::env::var("STRESS_WATERTIGHT_RAYS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2_500_000);
    let (rows, esc, wrong) = run(per_mesh, None);
    record(
        "watertight_1e7",
        json!({"escaped": esc, "hit_from_outside": wrong, "meshes": rows}),
    );
    assert_eq!(esc, 0, "rays escaped a closed mesh");
    assert_eq!(wrong, 0, "rays slipped through a surface");
}

/// The ray the 10^7 run found escaping spot.obj: it crosses triangle 2193, seen almost
/// edge-on, whose f32 t (0.42) was below pbrt's conservative bound (~2) and was rejected.
#[test]
fn edge_on_triangle_seen_from_inside_is_hit() {
    let spot = repo_assets().join("spot.obj");
    let scene = mesh_scene(&spot, [0.0; 3], 1.0);
    let o = Vec3::new(0.09179757, 0.4727541, -0.35982585);
    let d = Vec3::from_array([3206330531u32, 1061805742, 1030681085].map(f32::from_bits));
    let hit = scene
        .geometry
        .intersect(&Ray::new(o, d), f32::INFINITY, &mut TraversalCost::default())
        .expect("the ray leaves spot.obj through a triangle");
    // The f64 reference distance to the mesh along this ray.
    let reference = scene
        .geometry
        .world_triangles()
        .iter()
        .filter_map(|t| ray_tri_f64(o.as_dvec3(), d.as_dvec3(), t.map(|v| v.as_dvec3())))
        .filter(|&t| t > 0.0)
        .fold(f64::INFINITY, f64::min);
    assert!((hit.t as f64 - reference).abs() < 1e-5, "t = {} vs {reference}", hit.t);
}
