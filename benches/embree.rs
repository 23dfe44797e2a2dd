//! Glint's BVH against Embree 4 on the same triangles and the same rays, in one run.
//!
//! Meshes: the bunny, two interlocking bunnies and the 16-bunny grid of `throughput` (one
//! merged mesh each). Rays, per mesh: primary rays of the 1280x720 view that frames it
//! (closest hit), one shadow ray per primary hit toward a point light (any hit, as in
//! `throughput`), and incoherent rays: from every primary hit, the bounce a path tracer makes,
//! a cosine-distributed direction about the geometric normal (hash-based random numbers, so
//! the same every run) from an origin offset off the surface, traced both closest hit and any
//! hit (to infinity). Two more sets are traced by Glint a packet at a time
//! (`Geometry::intersect_packet` / `occluded_packet`, 64 consecutive rays each): the primary
//! rays reordered by 8x8 pixel blocks (`primary-8x8`) and the shadow rays of those blocks'
//! hits (`shadow-8x8`); Embree traces them ray by ray, as every set (embreex binds no packet
//! query).
//!
//! For each mesh the bench writes the world-space triangles (in Glint's order, so primitive
//! ids compare directly) and every ray set to raw little-endian files under
//! `target/bench/embree/<mesh>/`, and starts `scripts/embree_bench.py` on them (the Python of
//! `GLINT_EMBREE_PYTHON`, else `$CARGO_TARGET_DIR/mitsuba-venv/bin/python`, else
//! `target/mitsuba-venv/bin/python`; the script's docstring has the setup), which serves
//! commands on its stdin: Embree's build (`rtcCommitScene`, device "threads=N"), a pass of
//! its traversal through embreex (1 thread: one process; 2 threads: two forked processes
//! sharing the scene), its per-ray results. Glint's side is the BVH build (and leaf blocks,
//! as `throughput` times it) and the traversal through `Geometry::intersect` /
//! `Geometry::occluded`, on rayon pools of 1 and 2 threads. Glint's and Embree's repetitions
//! alternate (a busy spell on the machine slows both); each figure is the median.
//!
//! embreex traces one ray per call from a Python-held loop; the script measures what that
//! costs a ray (rays that start outside the mesh's box and point away), and the table also
//! gives Embree's rays per second with that cost taken out (an upper bound on Embree alone).
//!
//! Validation, every ray set: Glint and Embree must agree on which rays hit (at most 1e-5 of
//! the rays may differ, grazing edges) and, where both hit, on the distance within a relative
//! 1e-4 (the same allowance of rays); the bench panics otherwise. Every disagreeing ray is
//! settled by brute force over all triangles with Glint's watertight test, and the count
//! Glint gets right is reported.
//!
//! Without the Python or embreex the bench says so (first and last) and measures Glint only.
//! Writes `target/bench/embree.json`. `GLINT_BENCH_QUICK=1` runs one repetition,
//! `GLINT_BENCH_REPS=n` sets them (default 5); `GLINT_BENCH_SCENES=bunny` runs only those
//! meshes (and writes no JSON).

#[path = "common/blocks.rs"]
mod blocks;
#[path = "common/scenes.rs"]
mod scenes;

use blocks::in_blocks;
use glam::Vec3;
use glint::accel::triangle::{TriRay, intersect_triangle};
use glint::math::Ray;
use glint::math::float::offset_ray_origin;
use glint::math::sampling::{hash4, unit_f32};
use glint::math::warp::{Frame, square_to_cosine_hemisphere};
use glint::scene::Geometry;
use glint::scene::geometry::{Hit, PrimRef, TraversalCost};
use rayon::prelude::*;
use scenes::{HEIGHT, WIDTH, glint_bytes, glint_mesh_build, mrays, primary_rays, scenes, shadow_rays};
use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::Instant;

/// Seed of the incoherent rays' directions.
const SEED: u64 = 0x00e1_b4ee;
/// Rays a disagreement allowance is counted in: at most one in this many may differ.
const ALLOWED_ONE_IN: f64 = 1e5;
/// Relative distance tolerance where both engines hit.
const T_TOLERANCE: f32 = 1e-4;
const THREADS: [usize; 2] = [1, 2];

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Query {
    Closest,
    Occluded,
}

impl Query {
    fn name(self) -> &'static str {
        match self {
            Query::Closest => "closest",
            Query::Occluded => "occluded",
        }
    }
}

struct RaySet {
    name: &'static str,
    /// The file the rays are written to (two sets may share one).
    file: &'static str,
    query: Query,
    /// Glint traces the set through `Geometry::intersect_packet`, 64 consecutive rays (one
    /// 8x8 pixel block) at a time; Embree, as every set, ray by ray.
    packets: bool,
    rays: Vec<Ray>,
    t_max: Vec<f32>,
}

/// Per-ray results: the closest hit's (triangle, distance), or whether the ray is blocked.
enum Results {
    Closest(Vec<Option<(u32, f32)>>),
    Occluded(Vec<bool>),
}

/// One bounce ray per primary hit: a cosine-distributed direction about the geometric normal
/// on the side the primary ray came from, from the hit point offset off the surface.
fn incoherent_rays(g: &Geometry, primary: &[Ray]) -> Vec<Ray> {
    primary
        .par_iter()
        .enumerate()
        .filter_map(|(i, r)| {
            let h = g.intersect(r, f32::INFINITY, &mut TraversalCost::default())?;
            let s = g.surface(r, &h, |_| false);
            let ng = if s.ng.dot(r.d) > 0.0 { -s.ng } else { s.ng };
            let u = (
                unit_f32(hash4(SEED, i as u32, 0, 0, 0)),
                unit_f32(hash4(SEED, i as u32, 1, 0, 0)),
            );
            let wi = Frame::new(ng).to_world(square_to_cosine_hemisphere(u)).normalize();
            Some(Ray::new(offset_ray_origin(s.p, s.p_error, ng, wi), wi))
        })
        .collect()
}

fn ray_sets(g: &Geometry, pool: &rayon::ThreadPool) -> Vec<RaySet> {
    let primary = primary_rays(g);
    let blocks = in_blocks(&primary, WIDTH as usize, HEIGHT as usize);
    let (shadow, bounce, shadow_blocks) = pool.install(|| {
        (
            shadow_rays(g, &primary),
            incoherent_rays(g, &primary),
            shadow_rays(g, &blocks),
        )
    });
    let inf = |n: usize| vec![f32::INFINITY; n];
    let n = (primary.len(), bounce.len());
    vec![
        RaySet {
            name: "primary-8x8",
            file: "primary-8x8.rays",
            query: Query::Closest,
            packets: true,
            t_max: inf(n.0),
            rays: blocks,
        },
        RaySet {
            name: "primary",
            file: "primary.rays",
            query: Query::Closest,
            packets: false,
            t_max: inf(n.0),
            rays: primary,
        },
        RaySet {
            name: "shadow-8x8",
            file: "shadow-8x8.rays",
            query: Query::Occluded,
            packets: true,
            t_max: shadow_blocks.iter().map(|s| s.t_max).collect(),
            rays: shadow_blocks.iter().map(|s| s.ray).collect(),
        },
        RaySet {
            name: "shadow",
            file: "shadow.rays",
            query: Query::Occluded,
            packets: false,
            t_max: shadow.iter().map(|s| s.t_max).collect(),
            rays: shadow.iter().map(|s| s.ray).collect(),
        },
        RaySet {
            name: "incoherent",
            file: "incoherent.rays",
            query: Query::Closest,
            packets: false,
            t_max: inf(n.1),
            rays: bounce.clone(),
        },
        RaySet {
            name: "incoherent",
            file: "incoherent.rays",
            query: Query::Occluded,
            packets: false,
            t_max: inf(n.1),
            rays: bounce,
        },
    ]
}

fn write_f32(path: &Path, values: impl Iterator<Item = f32>) {
    let bytes: Vec<u8> = values.flat_map(f32::to_le_bytes).collect();
    std::fs::write(path, bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
}

fn read_raw(path: &Path) -> Vec<[u8; 4]> {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    b.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect()
}

/// The mesh and ray sets in the script's format (see `scripts/embree_bench.py`).
fn write_inputs(dir: &Path, name: &str, tris: &[[Vec3; 3]], sets: &[RaySet]) {
    std::fs::create_dir_all(dir).expect("bench dir");
    write_f32(
        &dir.join("vertices.f32"),
        tris.iter().flat_map(|t| t.iter().flat_map(|v| v.to_array())),
    );
    let idx: Vec<u8> = (0..tris.len() as u32 * 3).flat_map(u32::to_le_bytes).collect();
    std::fs::write(dir.join("indices.u32"), idx).expect("indices");
    let mut manifest = Vec::new();
    for s in sets {
        if !manifest.iter().any(|m: &Value| m["file"] == s.file) {
            write_f32(
                &dir.join(s.file),
                s.rays
                    .iter()
                    .zip(&s.t_max)
                    .flat_map(|(r, &t)| [r.o.x, r.o.y, r.o.z, 0.0, r.d.x, r.d.y, r.d.z, t]),
            );
        }
        manifest.push(json!({"name": s.name, "query": s.query.name(), "count": s.rays.len(), "file": s.file}));
    }
    let m = json!({"name": name, "triangles": tris.len(), "rays": manifest});
    std::fs::write(
        dir.join("manifest.json"),
        serde_json::to_string_pretty(&m).expect("json"),
    )
    .expect("manifest");
}

fn embree_python(root: &Path) -> PathBuf {
    if let Some(p) = std::env::var_os("GLINT_EMBREE_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = "mitsuba-venv/bin/python";
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(t) if Path::new(&t).join(venv).exists() => Path::new(&t).join(venv),
        _ => root.join("target").join(venv),
    }
}

/// `scripts/embree_bench.py` serving one mesh: commands in, one JSON answer each.
struct EmbreeProc {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
    info: Value,
}

impl EmbreeProc {
    /// Starts the script on a mesh directory; Err says why Embree cannot be measured.
    fn start(python: &Path, root: &Path, dir: &Path) -> Result<EmbreeProc, String> {
        if !python.exists() {
            return Err(format!(
                "no Python at {} (set GLINT_EMBREE_PYTHON, or see scripts/embree_bench.py for the venv)",
                python.display()
            ));
        }
        let mut child = Command::new(python)
            .arg(root.join("scripts/embree_bench.py"))
            .arg(dir)
            .current_dir(root)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("{}: {e}", python.display()));
        let stdin = child.stdin.take().expect("stdin");
        let mut stdout = BufReader::new(child.stdout.take().expect("stdout"));
        let mut line = String::new();
        stdout.read_line(&mut line).expect("read embree_bench.py");
        if line.is_empty() {
            let status = child.wait().expect("wait");
            if status.code() == Some(3) {
                return Err(format!("embreex or numpy is not installed for {}", python.display()));
            }
            panic!("scripts/embree_bench.py failed to start: {status}");
        }
        let info: Value = serde_json::from_str(&line).expect("embree_bench.py's first line");
        Ok(EmbreeProc {
            child,
            stdin,
            stdout,
            info,
        })
    }

    fn call(&mut self, cmd: Value) -> Value {
        writeln!(self.stdin, "{cmd}").expect("write to embree_bench.py");
        self.stdin.flush().expect("flush");
        let mut line = String::new();
        self.stdout.read_line(&mut line).expect("read embree_bench.py");
        assert!(!line.is_empty(), "scripts/embree_bench.py exited on {cmd}");
        serde_json::from_str(&line).expect("embree_bench.py answers JSON")
    }

    fn finish(self) {
        let EmbreeProc { mut child, stdin, .. } = self;
        drop(stdin);
        let status = child.wait().expect("wait");
        assert!(status.success(), "scripts/embree_bench.py: {status}");
    }
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("embree_bench.py: no {key} in {v}"))
}

/// Embree's per-ray results for one set, from the files the script wrote.
fn embree_results(dir: &Path, s: &RaySet) -> Results {
    match s.query {
        Query::Closest => {
            let prim = read_raw(&dir.join(format!("{}.prim.i32", s.name)));
            let t = read_raw(&dir.join(format!("{}.t.f32", s.name)));
            assert_eq!(prim.len(), s.rays.len(), "{}: Embree result count", s.name);
            Results::Closest(
                prim.iter()
                    .zip(&t)
                    .map(|(p, t)| {
                        let p = i32::from_le_bytes(*p);
                        (p >= 0).then(|| (p as u32, f32::from_le_bytes(*t)))
                    })
                    .collect(),
            )
        }
        Query::Occluded => {
            let b = std::fs::read(dir.join(format!("{}.occluded.u8", s.name))).expect("occluded.u8");
            assert_eq!(b.len(), s.rays.len(), "{}: Embree result count", s.name);
            Results::Occluded(b.iter().map(|&v| v != 0).collect())
        }
    }
}

/// A hit as the results compare it: (triangle, distance).
fn triangle_hit(h: Hit) -> (u32, f32) {
    match h.prim {
        PrimRef::Triangle(i) => (i, h.t),
        PrimRef::Sphere(_) => unreachable!("meshes only"),
    }
}

fn glint_hit(g: &Geometry, r: &Ray, t_max: f32) -> Option<(u32, f32)> {
    g.intersect(r, t_max, &mut TraversalCost::default()).map(triangle_hit)
}

/// The closest hits of a packet set (all limits infinite), 64 rays a packet.
fn glint_packet_hits(g: &Geometry, rays: &[Ray]) -> Vec<Option<Hit>> {
    let mut out = vec![None; rays.len()];
    g.intersect_packet(rays, f32::INFINITY, &mut TraversalCost::default(), &mut out);
    out
}

/// Which rays of a packet set are blocked, 64 rays a packet.
fn glint_packet_blocked(g: &Geometry, rays: &[Ray], t_max: &[f32]) -> Vec<bool> {
    let mut out = vec![false; rays.len()];
    g.occluded_packet(rays, t_max, &mut out);
    out
}

fn glint_results(g: &Geometry, s: &RaySet) -> Results {
    let pairs = || s.rays.par_iter().zip(&s.t_max);
    if s.packets && s.query == Query::Occluded {
        let blocked: Vec<bool> = s
            .rays
            .par_chunks(4096)
            .zip(s.t_max.par_chunks(4096))
            .flat_map_iter(|(r, t)| glint_packet_blocked(g, r, t))
            .collect();
        return Results::Occluded(blocked);
    }
    if s.packets {
        assert!(s.t_max.iter().all(|t| t.is_infinite()));
        let hits: Vec<Option<Hit>> = s
            .rays
            .par_chunks(4096)
            .flat_map_iter(|c| glint_packet_hits(g, c))
            .collect();
        return Results::Closest(hits.into_iter().map(|h| h.map(triangle_hit)).collect());
    }
    match s.query {
        Query::Closest => Results::Closest(pairs().map(|(r, &t)| glint_hit(g, r, t)).collect()),
        Query::Occluded => Results::Occluded(pairs().map(|(r, &t)| g.occluded(r, t)).collect()),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Seconds of one pass over the set on `pool`, and its hit count.
fn time_glint(g: &Geometry, s: &RaySet, pool: &rayon::ThreadPool) -> (f64, u64) {
    let t = Instant::now();
    let hits = pool.install(|| {
        s.rays
            .par_chunks(4096)
            .zip(s.t_max.par_chunks(4096))
            .map(|(rays, tm)| {
                match (s.packets, s.query) {
                    (true, Query::Closest) => {
                        return glint_packet_hits(g, rays).iter().filter(|h| h.is_some()).count() as u64;
                    }
                    (true, Query::Occluded) => {
                        return glint_packet_blocked(g, rays, tm).iter().filter(|&&b| b).count() as u64;
                    }
                    (false, _) => {}
                }
                rays.iter()
                    .zip(tm)
                    .filter(|&(r, &t)| match s.query {
                        Query::Closest => g.intersect(r, t, &mut TraversalCost::default()).is_some(),
                        Query::Occluded => g.occluded(r, t),
                    })
                    .count() as u64
            })
            .sum::<u64>()
    });
    (t.elapsed().as_secs_f64(), hits)
}

/// Seconds of Glint's BVH build on these triangles (bounds, BVH, leaf blocks: what
/// `throughput` times), checked to give the geometry's tree.
fn time_glint_build(g: &Geometry, tris: &[[Vec3; 3]], pool: &rayon::ThreadPool) -> f64 {
    let t = Instant::now();
    let (bvh, blocks) = pool.install(|| glint_mesh_build(tris));
    let secs = t.elapsed().as_secs_f64();
    assert_eq!(bvh.nodes, g.instances[0].blas.bvh.nodes, "deterministic build");
    assert_eq!(blocks.len(), g.instances[0].blas.blocks.len());
    secs
}

/// The closest hit over all triangles with Glint's watertight test.
fn brute_closest(tris: &[[Vec3; 3]], r: &Ray, t_max: f32) -> Option<f32> {
    let tr = TriRay::new(r.o, r.d);
    tris.par_iter()
        .filter_map(|p| intersect_triangle(&tr, p[0], p[1], p[2], t_max).map(|h| h.t))
        .min_by(f32::total_cmp)
}

fn t_agrees(a: f32, b: f32) -> bool {
    (a - b).abs() <= T_TOLERANCE * a.abs().max(b.abs())
}

/// Agreement of Glint's and Embree's per-ray results: rays whose hit/miss differs, rays both
/// hit at distances further apart than the tolerance, rays both hit on different triangles
/// (for information: equal distances on two triangles sharing an edge), and of the rays in the
/// first two groups, how many brute force says Glint got right.
#[derive(Default, Debug)]
struct Agreement {
    hit_differs: usize,
    t_differs: usize,
    prim_differs: usize,
    settled: usize,
    glint_right: usize,
    max_rel_t: f32,
}

/// At most this many disagreeing rays are settled by brute force (each is a pass over every
/// triangle).
const BRUTE_LIMIT: usize = 200;

fn compare(s: &RaySet, tris: &[[Vec3; 3]], glint: &Results, embree: &Results) -> Agreement {
    let mut a = Agreement::default();
    let mut doubtful = Vec::new();
    match (glint, embree) {
        (Results::Closest(gv), Results::Closest(ev)) => {
            for (i, (gh, eh)) in gv.iter().zip(ev).enumerate() {
                match (gh, eh) {
                    (Some((gp, gt)), Some((ep, et))) => {
                        a.max_rel_t = a.max_rel_t.max((gt - et).abs() / gt.abs().max(et.abs()));
                        if !t_agrees(*gt, *et) {
                            a.t_differs += 1;
                            doubtful.push(i);
                        }
                        a.prim_differs += usize::from(gp != ep);
                    }
                    (None, None) => {}
                    _ => {
                        a.hit_differs += 1;
                        doubtful.push(i);
                    }
                }
            }
            for &i in doubtful.iter().take(BRUTE_LIMIT) {
                let b = brute_closest(tris, &s.rays[i], s.t_max[i]);
                let right = match (gv[i], b) {
                    (Some((_, gt)), Some(bt)) => t_agrees(gt, bt),
                    (None, None) => true,
                    _ => false,
                };
                a.settled += 1;
                a.glint_right += usize::from(right);
            }
        }
        (Results::Occluded(gv), Results::Occluded(ev)) => {
            doubtful.extend((0..gv.len()).filter(|&i| gv[i] != ev[i]));
            a.hit_differs = doubtful.len();
            for &i in doubtful.iter().take(BRUTE_LIMIT) {
                let b = brute_closest(tris, &s.rays[i], s.t_max[i]).is_some();
                a.settled += 1;
                a.glint_right += usize::from(gv[i] == b);
            }
        }
        _ => unreachable!("same query on both sides"),
    }
    a
}

fn hit_count(r: &Results) -> usize {
    match r {
        Results::Closest(v) => v.iter().filter(|h| h.is_some()).count(),
        Results::Occluded(v) => v.iter().filter(|&&b| b).count(),
    }
}

/// The goal Glint's rays per second are measured against, as a ratio to Embree's.
fn goal(s: &RaySet) -> f64 {
    if s.name == "incoherent" { 1.0 } else { 1.2 }
}

fn main() {
    let quick = std::env::var_os("GLINT_BENCH_QUICK").is_some();
    let reps = std::env::var("GLINT_BENCH_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(if quick { 1 } else { 5 });
    let only: Option<Vec<String>> = std::env::var("GLINT_BENCH_SCENES")
        .ok()
        .map(|v| v.split(',').map(str::to_owned).collect());
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let python = embree_python(root);
    let mut missing: Option<String> = None;
    let mut info = Value::Null;
    let pools: Vec<rayon::ThreadPool> = THREADS
        .iter()
        .map(|&t| rayon::ThreadPoolBuilder::new().num_threads(t).build().expect("pool"))
        .collect();
    let (mut rows, mut builds, mut table, mut build_table, mut failures) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for sc in scenes().into_iter().filter(|s| s.name != "cornell box") {
        if only.as_ref().is_some_and(|o| !o.iter().any(|n| n == sc.name)) {
            continue;
        }
        let g = pools[1].install(|| Geometry::build(&sc.objects));
        let tris = g.world_triangles();
        let sets = ray_sets(&g, &pools[1]);
        let key: String = sc
            .name
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
            .collect();
        let dir = root.join("target/bench/embree").join(&key);
        write_inputs(&dir, sc.name, &tris, &sets);
        println!(
            "{}: {} triangles, rays {}",
            sc.name,
            tris.len(),
            sets.iter()
                .map(|s| format!("{} {} {}", s.name, s.query.name(), s.rays.len()))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let mut embree = match missing {
            Some(_) => None,
            None => match EmbreeProc::start(&python, root, &dir) {
                Ok(p) => {
                    info = p.info.clone();
                    Some(p)
                }
                Err(m) => {
                    println!("*** Embree NOT measured: {m}; Glint only ***");
                    missing = Some(m);
                    None
                }
            },
        };
        let bytes_per_tri = glint_bytes(&g) as f64 / tris.len() as f64;
        // Builds, then each ray set's passes: Glint's and Embree's repetitions alternate, so a
        // busy spell on the machine slows both.
        for (ti, &threads) in THREADS.iter().enumerate() {
            let (mut gt, mut et) = (Vec::new(), Vec::new());
            for _ in 0..reps {
                gt.push(time_glint_build(&g, &tris, &pools[ti]));
                if let Some(e) = embree.as_mut() {
                    et.push(num(&e.call(json!({"op": "build", "threads": threads})), "seconds"));
                }
            }
            let gb = median(gt);
            let eb = (!et.is_empty()).then(|| median(et));
            build_table.push(format!(
                "| {} | {} | {} | {:.1} | {} | {} | {:.0} |",
                sc.name,
                tris.len(),
                threads,
                gb * 1e3,
                eb.map_or("-".into(), |e| format!("{:.1}", e * 1e3)),
                eb.map_or("-".into(), |e| format!("{:.2}x", e / gb)),
                bytes_per_tri
            ));
            builds.push(json!({
                "mesh": sc.name, "triangles": tris.len(), "threads": threads,
                "glint_build_ms": gb * 1e3, "embree_build_ms": eb.map(|e| e * 1e3),
                "glint_bytes_per_triangle": bytes_per_tri,
            }));
        }
        for s in &sets {
            let q = json!({"rays": s.name, "query": s.query.name()});
            let with = |op: &str, extra: Value| {
                let mut c = q.clone();
                c["op"] = op.into();
                if let (Some(c), Some(x)) = (c.as_object_mut(), extra.as_object()) {
                    c.extend(x.clone());
                }
                c
            };
            let gres = pools[1].install(|| glint_results(&g, s));
            let ghits = hit_count(&gres);
            let mut eside = None;
            if let Some(e) = embree.as_mut() {
                let r = e.call(with("results", json!({})));
                let binding = num(&e.call(with("binding", json!({}))), "ns_per_ray");
                let eres = embree_results(&dir, s);
                assert_eq!(
                    r["hits"].as_u64(),
                    Some(hit_count(&eres) as u64),
                    "Embree's results file"
                );
                let a = pools[1].install(|| compare(s, &tris, &gres, &eres));
                let allowed = (s.rays.len() as f64 / ALLOWED_ONE_IN).floor() as usize;
                println!(
                    "  {} {} ({}): hits Glint {} Embree {}; hit/miss differs on {} rays, distance (> {T_TOLERANCE} relative) \
                     on {}, other triangle at the same distance on {}; largest relative distance difference {:.2e}; \
                     brute force settles {} of them, Glint right on {} (allowed {allowed} each)",
                    sc.name,
                    s.name,
                    s.query.name(),
                    ghits,
                    hit_count(&eres),
                    a.hit_differs,
                    a.t_differs,
                    a.prim_differs,
                    a.max_rel_t,
                    a.settled,
                    a.glint_right,
                );
                if a.hit_differs > allowed || a.t_differs > allowed {
                    failures.push(format!(
                        "{} {} {}: {a:?} (allowed {allowed})",
                        sc.name,
                        s.name,
                        s.query.name()
                    ));
                }
                eside = Some((r, binding, a, hit_count(&eres) as u64));
            }
            for (ti, &threads) in THREADS.iter().enumerate() {
                let (mut gt, mut et) = (Vec::new(), Vec::new());
                for _ in 0..reps {
                    let (secs, hits) = time_glint(&g, s, &pools[ti]);
                    assert_eq!(hits as usize, ghits, "Glint hit count, {threads} threads");
                    gt.push(secs);
                    if let (Some(e), Some((_, _, _, eh))) = (embree.as_mut(), &eside) {
                        let r = e.call(with("trace", json!({"threads": threads})));
                        assert_eq!(r["hits"].as_u64(), Some(*eh), "Embree hit count, {threads} threads");
                        et.push(num(&r, "seconds"));
                    }
                }
                let gs = median(gt);
                let gm = mrays(s.rays.len(), gs);
                let es = (!et.is_empty()).then(|| median(et));
                let em = es.map(|e| mrays(s.rays.len(), e));
                // Embree's traversal alone: its seconds less the binding's per-ray cost (each
                // process pays it on its share of the rays).
                let enet = es.zip(eside.as_ref()).map(|(e, (_, ns, _, _))| {
                    mrays(s.rays.len(), e - ns * 1e-9 * s.rays.len() as f64 / threads as f64)
                });
                let fmt = |v: Option<f64>, p: &str| v.map_or("-".into(), |x| format!("{x:.2}{p}"));
                table.push(format!(
                    "| {} | {} ({}) | {} | {:.2} | {} | {} | {} | {} | {:.1}x |",
                    sc.name,
                    s.name,
                    s.query.name(),
                    threads,
                    gm,
                    fmt(em, ""),
                    fmt(em.map(|e| gm / e), "x"),
                    fmt(enet, ""),
                    fmt(enet.map(|e| gm / e), "x"),
                    goal(s)
                ));
                rows.push(json!({
                    "mesh": sc.name, "triangles": tris.len(), "rays": s.name, "query": s.query.name(),
                    "count": s.rays.len(), "threads": threads,
                    "glint": { "seconds": gs, "mrays_s": gm, "hits": ghits },
                    "embree": eside.as_ref().map(|(r, ns, _, eh)| json!({
                        "seconds": es, "mrays_s": em, "hits": eh,
                        "mrays_s_less_binding": enet, "binding_ns_per_ray": ns,
                        "checksum": r["checksum"],
                    })),
                    "ratio": em.map(|e| gm / e),
                    "ratio_to_embree_less_binding": enet.map(|e| gm / e),
                    "goal_ratio": goal(s),
                    "agreement": eside.as_ref().map(|(_, _, a, _)| json!({
                        "hit_differs": a.hit_differs, "t_differs": a.t_differs, "prim_differs": a.prim_differs,
                        "max_rel_t_diff": a.max_rel_t, "brute_force_settled": a.settled, "glint_right": a.glint_right,
                    })),
                }));
            }
        }
        if let Some(e) = embree {
            e.finish();
        }
    }
    println!();
    println!(
        "| mesh | rays (query) | threads | Glint Mrays/s | Embree Mrays/s | ratio | Embree less binding | ratio to that | goal |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for l in &table {
        println!("{l}");
    }
    println!();
    println!(
        "| mesh | triangles | threads | Glint build ms | Embree build ms | ratio (Embree ms / Glint ms) | Glint B/tri |"
    );
    println!("|---|---|---|---|---|---|---|");
    for l in &build_table {
        println!("{l}");
    }
    if let Some(m) = &missing {
        println!("*** Embree NOT measured: {m}; the figures above are Glint's only ***");
    }
    assert!(
        failures.is_empty(),
        "Glint and Embree disagree beyond the allowance:\n{}",
        failures.join("\n")
    );
    if only.is_some() {
        return;
    }
    let out = root.join("target/bench/embree.json");
    let doc = json!({
        "reps": reps,
        "embree_measured": missing.is_none(),
        "embree_missing": missing,
        "embree": info,
        "rays": rows,
        "builds": builds,
    });
    std::fs::write(&out, serde_json::to_string_pretty(&doc).expect("json")).expect("write embree.json");
    println!("wrote {}", out.display());
}
