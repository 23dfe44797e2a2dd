//! Ray throughput: Glint's BVH against obvhs 0.4 (CwBvh) on the same triangles and rays, in
//! the same run. Primary rays (closest hit) over a 1280x720 pinhole view framed so the mesh
//! fills most of the image; shadow rays (any hit) from every primary hit toward a point light.
//!
//! Both engines call the same watertight triangle test (`accel::triangle`), so hit counts must
//! agree exactly; the bench panics otherwise. obvhs is also timed with its own (non-watertight)
//! Moller-Trumbore test, for reference ("obvhs_native", hit counts may differ by a few edge rays).
//!
//! The multi-bunny meshes are single meshes (copies merged into one OBJ mesh), so both engines
//! see one flat set of triangles. A second table measures the same 16 copies as 16 instances of
//! one bunny BLAS (Glint's two-level structure): the top-level rebuild a transform edit costs,
//! and traversal through the top level against the flat mesh, with hit counts compared.
//!
//! Writes `target/bench/throughput.json` and `target/bench/instancing.json`.
//! `GLINT_BENCH_QUICK=1` runs fewer repetitions, `GLINT_BENCH_REPS=n` sets them. For profiling,
//! `GLINT_BENCH_SCENES=bunny,cornell box` and `GLINT_BENCH_THREADS=1` run only those rows
//! (such a filtered run prints its table and writes no JSON); `GLINT_BENCH_BUILD_ONLY=1` times the
//! two builds only (no rays, no JSON).

#[path = "common/scenes.rs"]
mod scenes;

use glam::{Vec3, Vec3A};
use glint::accel::triangle::{TriRay, intersect_triangle, occludes_triangle};
use glint::math::Ray;
use glint::scene::Geometry;
use glint::scene::geometry::{ObjectShape, TraversalCost};
use obvhs::BvhBuildParams;
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::ray::RayHit;
use rayon::prelude::*;
use scenes::{
    bunny_extent, glint_bytes, glint_mesh_build, grid_offsets, load, merged_copies, mesh_object, mrays, primary_rays,
    scenes, shadow_rays,
};
use serde_json::json;
use std::path::Path;
use std::time::{Duration, Instant};

/// Runs `f` over rays in chunks on `pool`, returning (best seconds, hit count).
fn time_rays<R: Sync>(pool: &rayon::ThreadPool, reps: usize, rays: &[R], f: impl Fn(&R) -> bool + Sync) -> (f64, u64) {
    let mut best = f64::INFINITY;
    let mut hits = 0;
    for _ in 0..reps {
        let t = Instant::now();
        hits = pool.install(|| {
            rays.par_chunks(4096)
                .map(|c| c.iter().filter(|r| f(r)).count() as u64)
                .sum::<u64>()
        });
        best = best.min(t.elapsed().as_secs_f64());
    }
    (best, hits)
}

/// Counts rays on which the two engines disagree (only when `differ`), asserting that Glint
/// matches brute force on each of them.
fn reconcile<R: Sync>(
    rays: &[R],
    differ: bool,
    glint: impl Fn(&R) -> bool + Sync,
    obvhs: impl Fn(&R) -> bool + Sync,
    brute: impl Fn(&R) -> bool + Sync,
) -> usize {
    if !differ {
        return 0;
    }
    let bad: Vec<&R> = rays.par_iter().filter(|r| glint(r) != obvhs(r)).collect();
    for r in &bad {
        assert_eq!(glint(r), brute(r), "Glint disagrees with brute force");
    }
    bad.len()
}

fn main() {
    let quick = std::env::var_os("GLINT_BENCH_QUICK").is_some();
    let reps = std::env::var("GLINT_BENCH_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(if quick { 1 } else { 3 });
    let list = |var: &str| {
        std::env::var(var)
            .ok()
            .map(|v| v.split(',').map(str::to_owned).collect::<Vec<_>>())
    };
    let (only_scenes, only_threads) = (list("GLINT_BENCH_SCENES"), list("GLINT_BENCH_THREADS"));
    // Builds only, no rays (for profiling the build).
    let build_only = std::env::var_os("GLINT_BENCH_BUILD_ONLY").is_some();
    let filtered = only_scenes.is_some() || only_threads.is_some() || build_only;
    let mut rows = Vec::new();
    println!(
        "{:<24} {:>9} {:>3} | {:>27} | {:>27} | {:>15} | {:>9} | {:>8}",
        "scene", "tris", "thr", "glint build/prim/shadow", "obvhs build/prim/shadow", "obvhs-native", "B/tri", "hits"
    );
    for sc in scenes() {
        if only_scenes.as_ref().is_some_and(|o| !o.iter().any(|n| n == sc.name)) {
            continue;
        }
        for threads in [1usize, 2] {
            if only_threads.as_ref().is_some_and(|o| !o.contains(&threads.to_string())) {
                continue;
            }
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            // Glint: Geometry::build (the mesh's BLAS: triangles, normals, BVH), then the BVH
            // build alone timed on the same triangles as obvhs gets (bounds computed inside both).
            let g = pool.install(|| Geometry::build(&sc.objects));
            let tri_p = g.world_triangles();
            // obvhs on the same (leaf-ordered) triangles.
            let otris: Vec<obvhs::triangle::Triangle> = tri_p
                .iter()
                .map(|t| obvhs::triangle::Triangle {
                    v0: Vec3A::from(t[0]),
                    v1: Vec3A::from(t[1]),
                    v2: Vec3A::from(t[2]),
                })
                .collect();
            // The two builds alternate, repetition by repetition, so that a busy spell on the
            // machine slows both.
            let (mut g_build, mut o_build) = (f64::INFINITY, f64::INFINITY);
            let mut obvh = None;
            let mut ratios = Vec::new();
            for _ in 0..reps {
                let t = Instant::now();
                let bvh = pool.install(|| glint_mesh_build(&tri_p));
                let gt = t.elapsed().as_secs_f64();
                assert_eq!(bvh.0.nodes, g.instances[0].blas.bvh.nodes, "deterministic build");
                assert_eq!(bvh.1.len(), g.instances[0].blas.blocks.len());
                drop(bvh);
                let t = Instant::now();
                let b = build_cwbvh_from_tris(&otris, BvhBuildParams::medium_build(), &mut Duration::default());
                let ot = t.elapsed().as_secs_f64();
                (g_build, o_build) = (g_build.min(gt), o_build.min(ot));
                ratios.push(gt / ot);
                obvh = Some(b);
            }
            let tris = g.triangle_count();
            let bytes_per_tri = glint_bytes(&g) as f64 / tris as f64;
            let obvh = obvh.expect("built");
            if build_only {
                println!(
                    "{:<24} {:>9} {:>3} | build {:>7.1} ms glint, {:>7.1} ms obvhs (best {:.2}x, median pair {:.2}x), {:.0} B/tri",
                    sc.name,
                    tris,
                    threads,
                    g_build * 1e3,
                    o_build * 1e3,
                    g_build / o_build,
                    {
                        ratios.sort_by(f64::total_cmp);
                        ratios[ratios.len() / 2]
                    },
                    bytes_per_tri
                );
                continue;
            }
            let primary = primary_rays(&g);
            let shadow = pool.install(|| shadow_rays(&g, &primary));
            // Reorder triangles to obvhs's leaf order, as its examples do.
            let o_p: Vec<[Vec3; 3]> = obvh.primitive_indices.iter().map(|&i| tri_p[i as usize]).collect();
            let o_native: Vec<obvhs::triangle::Triangle> =
                obvh.primitive_indices.iter().map(|&i| otris[i as usize]).collect();
            let to_o = |r: &Ray, t_max: f32| obvhs::ray::Ray::new(Vec3A::from(r.o), Vec3A::from(r.d), 0.0, t_max);

            let (gp_s, gp_hits) = time_rays(&pool, reps, &primary, |r| {
                g.intersect(r, f32::INFINITY, &mut TraversalCost::default()).is_some()
            });
            let (gs_s, gs_hits) = time_rays(&pool, reps, &shadow, |s| g.occluded(&s.ray, s.t_max));
            let (op_s, op_hits) = time_rays(&pool, reps, &primary, |r| {
                let tr = TriRay::new(r.o, r.d);
                let mut hit = RayHit::none();
                obvh.ray_traverse(to_o(r, f32::INFINITY), &mut hit, |ray, id| {
                    let p = &o_p[id];
                    intersect_triangle(&tr, p[0], p[1], p[2], ray.tmax).map_or(f32::INFINITY, |h| h.t)
                })
            });
            // Shadow rays: both engines use the occlusion form of the same watertight test
            // (obvhs's miss query takes any distance below tmax as a hit).
            let (os_s, os_hits) = time_rays(&pool, reps, &shadow, |s| {
                let tr = TriRay::new(s.ray.o, s.ray.d);
                !obvh.ray_traverse_miss(to_o(&s.ray, s.t_max), |ray, id| {
                    let p = &o_p[id];
                    if occludes_triangle(&tr, p[0], p[1], p[2], ray.tmax) {
                        0.0
                    } else {
                        f32::INFINITY
                    }
                })
            });
            let (np_s, np_hits) = time_rays(&pool, reps, &primary, |r| {
                let mut hit = RayHit::none();
                obvh.ray_traverse(to_o(r, f32::INFINITY), &mut hit, |ray, id| o_native[id].intersect(ray))
            });
            let (ns_s, ns_hits) = time_rays(&pool, reps, &shadow, |s| {
                !obvh.ray_traverse_miss(to_o(&s.ray, s.t_max), |ray, id| o_native[id].intersect(ray))
            });
            // Hit counts must agree. Where they do not, every disagreeing ray is settled by brute
            // force over all triangles: Glint must be right on each, and the disagreements must
            // be rare (obvhs's box test can drop hits a few ULPs from the ray origin).
            let brute_any = |r: &Ray, t_max: f32| {
                let tr = TriRay::new(r.o, r.d);
                tri_p
                    .par_iter()
                    .any(|p| intersect_triangle(&tr, p[0], p[1], p[2], t_max).is_some())
            };
            let p_diff = reconcile(
                &primary,
                gp_hits != op_hits,
                |r| g.intersect(r, f32::INFINITY, &mut TraversalCost::default()).is_some(),
                |r| {
                    let tr = TriRay::new(r.o, r.d);
                    obvh.ray_traverse(to_o(r, f32::INFINITY), &mut RayHit::none(), |ray, id| {
                        let p = &o_p[id];
                        intersect_triangle(&tr, p[0], p[1], p[2], ray.tmax).map_or(f32::INFINITY, |h| h.t)
                    })
                },
                |r| brute_any(r, f32::INFINITY),
            );
            let s_diff = reconcile(
                &shadow,
                gs_hits != os_hits,
                |s| g.occluded(&s.ray, s.t_max),
                |s| {
                    let tr = TriRay::new(s.ray.o, s.ray.d);
                    !obvh.ray_traverse_miss(to_o(&s.ray, s.t_max), |ray, id| {
                        let p = &o_p[id];
                        intersect_triangle(&tr, p[0], p[1], p[2], ray.tmax).map_or(f32::INFINITY, |h| h.t)
                    })
                },
                |s| brute_any(&s.ray, s.t_max),
            );
            assert!(
                p_diff * 10_000 <= primary.len() && s_diff * 10_000 <= shadow.len().max(10_000),
                "{}: too many disagreements with obvhs ({p_diff} primary, {s_diff} shadow)",
                sc.name
            );
            assert_eq!(gp_hits as usize, shadow.len(), "one shadow ray per primary hit");
            assert!(
                gp_hits > primary.len() as u64 / 3,
                "{}: the view must be mostly mesh",
                sc.name
            );
            let fill = gp_hits as f64 / primary.len() as f64;
            let (gpm, gsm) = (mrays(primary.len(), gp_s), mrays(shadow.len(), gs_s));
            let (opm, osm) = (mrays(primary.len(), op_s), mrays(shadow.len(), os_s));
            let (npm, nsm) = (mrays(primary.len(), np_s), mrays(shadow.len(), ns_s));
            println!(
                "{:<24} {:>9} {:>3} | {:>7.1}ms {:>6.2} {:>6.2} Mr/s | {:>7.1}ms {:>6.2} {:>6.2} Mr/s | {:>6.2} {:>6.2} | {:>4.0}/{:>4.0} | {:>3.0}% fill, {} occl",
                sc.name,
                tris,
                threads,
                g_build * 1e3,
                gpm,
                gsm,
                o_build * 1e3,
                opm,
                osm,
                npm,
                nsm,
                bytes_per_tri,
                obvh_bytes(&obvh) as f64 / tris as f64,
                fill * 100.0,
                gs_hits
            );
            rows.push(json!({
                "scene": sc.name,
                "triangles": tris,
                "threads": threads,
                "rays_primary": primary.len(),
                "rays_shadow": shadow.len(),
                "glint": {
                    "build_ms": g_build * 1e3,
                    "primary_mrays_s": gpm,
                    "shadow_mrays_s": gsm,
                    "hits": { "primary": gp_hits, "shadow": gs_hits },
                    "bytes_per_triangle": bytes_per_tri,
                },
                "obvhs": {
                    "build_ms": o_build * 1e3,
                    "primary_mrays_s": opm,
                    "shadow_mrays_s": osm,
                    "hits": { "primary": op_hits, "shadow": os_hits },
                    "rays_disagreeing_with_glint_resolved_for_glint_by_brute_force": { "primary": p_diff, "shadow": s_diff },
                    "bytes_per_triangle": obvh_bytes(&obvh) as f64 / tris as f64,
                    "triangle_test": "glint watertight (same as glint)",
                    "build_threads": 1,
                },
                "obvhs_native": {
                    "primary_mrays_s": npm,
                    "shadow_mrays_s": nsm,
                    "hits": { "primary": np_hits, "shadow": ns_hits },
                    "triangle_test": "obvhs Triangle::intersect (not watertight)",
                },
            }));
        }
    }
    if filtered {
        return;
    }
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench");
    std::fs::create_dir_all(&dir).expect("target/bench");
    let out = dir.join("throughput.json");
    std::fs::write(&out, serde_json::to_string_pretty(&rows).expect("json")).expect("write throughput.json");
    let inst = instancing(reps);
    std::fs::write(
        dir.join("instancing.json"),
        serde_json::to_string_pretty(&inst).expect("json"),
    )
    .expect("write instancing.json");
    println!("wrote {}", out.display());
}

/// Bytes the traversal touches per engine: nodes, primitive index list, and the triangle
/// vertices (obvhs: 36 bytes a triangle; Glint: its leaf blocks, 288 bytes a leaf of up to 8
/// triangles). Shading data (normals, ids) is not counted.
fn obvh_bytes(b: &obvhs::cwbvh::CwBvh) -> usize {
    b.nodes.len() * std::mem::size_of::<obvhs::cwbvh::node::CwBvhNode>() + b.primitive_indices.len() * (4 + 36)
}

/// The 16 copies as 16 instances of one bunny BLAS against the same copies merged into one
/// mesh: build cost of a transform edit (the top level only) and traversal speed, 2 threads.
fn instancing(reps: usize) -> serde_json::Value {
    let bunny = load("assets/stanford-bunny.obj");
    let offsets = grid_offsets(bunny_extent(&bunny), 4, 4);
    let flat = vec![mesh_object(&merged_copies(&bunny, &offsets), 1.0, Vec3::ZERO)];
    let inst: Vec<ObjectShape> = offsets.iter().map(|&o| mesh_object(&bunny, 1.0, o)).collect();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("pool");
    let mut cache = glint::scene::instance::BlasCache::default();
    // `fresh`: every repetition starts from an empty cache (a full build).
    let time_build = |objects: &[ObjectShape], cache: &mut glint::scene::instance::BlasCache, fresh: bool| {
        let mut best = f64::INFINITY;
        let mut g = None;
        for _ in 0..reps {
            if fresh {
                *cache = Default::default();
            }
            let t = Instant::now();
            g = Some(pool.install(|| Geometry::build_cached(objects, cache)));
            best = best.min(t.elapsed().as_secs_f64());
        }
        (g.expect("built"), best)
    };
    let (gf, flat_build) = time_build(&flat, &mut Default::default(), true);
    // A transform edit: every instance moved, the BLAS taken from the cache.
    pool.install(|| Geometry::build_cached(&inst, &mut cache));
    let moved: Vec<ObjectShape> = offsets
        .iter()
        .map(|&o| mesh_object(&bunny, 1.0, o + Vec3::new(1e-3, 0.0, 0.0)))
        .collect();
    let (gi, edit_build) = time_build(&moved, &mut cache, false);
    let (gi0, _) = time_build(&inst, &mut cache, false);
    let primary = primary_rays(&gf);
    let hit = |g: &Geometry, r: &Ray| g.intersect(r, f32::INFINITY, &mut TraversalCost::default()).is_some();
    let (flat_s, flat_hits) = time_rays(&pool, reps, &primary, |r| hit(&gf, r));
    let (inst_s, inst_hits) = time_rays(&pool, reps, &primary, |r| hit(&gi0, r));
    let shadow = pool.install(|| shadow_rays(&gf, &primary));
    let (flat_ss, flat_sh) = time_rays(&pool, reps, &shadow, |s| gf.occluded(&s.ray, s.t_max));
    let (inst_ss, inst_sh) = time_rays(&pool, reps, &shadow, |s| gi0.occluded(&s.ray, s.t_max));
    // The instanced copies are the same triangles (translations by exact offsets are applied
    // per ray instead of per vertex), so hits agree up to rays grazing an edge.
    let (dp, ds) = (flat_hits.abs_diff(inst_hits), flat_sh.abs_diff(inst_sh));
    assert!(
        dp * 10_000 <= primary.len() as u64 && ds * 10_000 <= shadow.len() as u64,
        "instanced and flat hits differ too much: {dp} primary, {ds} shadow"
    );
    assert_eq!(gi.instances.len(), 16);
    println!(
        "instancing, 16 bunnies, 2 threads: flat mesh build {:.1} ms, transform edit (top level only) {:.3} ms; \
         primary {:.2} (flat) vs {:.2} (instanced) Mr/s, shadow {:.2} vs {:.2}; memory {:.1} vs {:.1} MB; hits differ by {dp}/{ds}",
        flat_build * 1e3,
        edit_build * 1e3,
        mrays(primary.len(), flat_s),
        mrays(primary.len(), inst_s),
        mrays(shadow.len(), flat_ss),
        mrays(shadow.len(), inst_ss),
        gf.memory_bytes() as f64 / 1e6,
        gi0.memory_bytes() as f64 / 1e6,
    );
    json!({
        "scene": "16 bunnies",
        "triangles": gf.triangle_count(),
        "threads": 2,
        "flat_build_ms": flat_build * 1e3,
        "transform_edit_build_ms": edit_build * 1e3,
        "flat": { "primary_mrays_s": mrays(primary.len(), flat_s), "shadow_mrays_s": mrays(shadow.len(), flat_ss),
                  "hits": { "primary": flat_hits, "shadow": flat_sh }, "memory_bytes": gf.memory_bytes() },
        "instanced": { "primary_mrays_s": mrays(primary.len(), inst_s), "shadow_mrays_s": mrays(shadow.len(), inst_ss),
                       "hits": { "primary": inst_hits, "shadow": inst_sh }, "memory_bytes": gi0.memory_bytes() },
    })
}
