//! Where an image's time goes, measured against its own rays' pure traversal in the same run
//! on the same threads (ratios, not absolute times, are the figures to trust here):
//!
//! - Primary-only image: the bunny scene at 1280x720, 1 spp, `max_depth = 0`, no lights,
//!   through `render_image` (the headless render's path: camera rays, shading, the film),
//!   against tracing the same camera rays (the same sample points through the same camera)
//!   with `Scene::intersect` alone. The ratio is the image's ray rate over the traversal's
//!   (goal: 0.8x). Validated: the traversal's hits are the pixels the depth view sees a
//!   surface in. For reference, the same rays traced in 8x8-block packets
//!   (`Geometry::intersect_packet`, which the renderer does not use yet), checked to hit as
//!   often.
//! - Path-traced image: `cornell_emissive` at 1280x720, 1 spp: samples per second, and its
//!   time split into traversal (every ray it traced, recorded per pixel and replayed with
//!   `intersect` / `occluded_skipping`), sampling (as many 2D sample points drawn, alone) and
//!   the rest, shading (BSDFs, light sampling, hit reconstruction, the film). Validated: the
//!   recorded paths reproduce the image bit for bit and number the rays its counters do. The
//!   replay tests no instance skip (the planar-mesh one), so traversal's share is if anything
//!   overstated.
//!
//! Writes `target/bench/image_cost.json`. `GLINT_BENCH_REPS=n` sets the repetitions (medians).

#[path = "common/blocks.rs"]
mod blocks;

use blocks::in_blocks;
use glam::Vec3;
use glint::math::Ray;
use glint::math::sampling::{PixelSample, PixelSampler};
use glint::scene::geometry::{NO_INSTANCE, TraversalCost};
use glint::scene::{Scene, SceneBuilder, SceneSource};
use glint::scene_desc::{SceneDesc, View};
use glint::tracer::RayCounters;
use glint::tracer::integrator::{Branch, RayRecorder, ShadowRecord, Tracer};
use glint::tracer::render::{RenderOptions, render_image, thread_pool};
use rayon::prelude::*;
use serde_json::json;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

const WIDTH: u32 = 1280;
const HEIGHT: u32 = 720;
/// The primary-only image's goal: its ray rate over the same rays' traversal rate.
const PRIMARY_GOAL: f64 = 0.8;

fn load(name: &str, edit: impl FnOnce(&mut SceneDesc)) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name);
    let (mut desc, src) = SceneSource::read(&path).expect("shipped scene");
    (desc.render.width, desc.render.height, desc.render.spp) = (WIDTH, HEIGHT, 1);
    edit(&mut desc);
    SceneBuilder::default().build(&desc, &src).expect("scene builds")
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn render(scene: &Scene, threads: usize) -> glint::tracer::render::RenderOutput {
    let opts = RenderOptions {
        threads,
        ..RenderOptions::default()
    };
    render_image(scene, &opts, &|_| {})
}

/// The pinhole camera's ray through `sample`'s point in pixel `(x, y)`, as `render_image`
/// makes it.
fn camera_ray(scene: &Scene, x: u32, y: u32, sample: PixelSample) -> Ray {
    let (u, v) = sample.pixel_offset();
    scene.camera.generate_ray(x as f32 + u, y as f32 + v, (0.5, 0.5))
}

/// The camera ray of sample 0 of every pixel, row by row: what `render_image` traces first
/// (the pixel's sample point through the camera), made on `pool`'s threads.
fn camera_rays(scene: &Scene, pool: &rayon::ThreadPool) -> Vec<Ray> {
    let (w, h) = (scene.settings.width, scene.settings.height);
    assert!(scene.camera.aperture_radius <= 0.0, "a pinhole camera (no lens sample)");
    pool.install(|| {
        (0..h)
            .into_par_iter()
            .flat_map_iter(|y| {
                (0..w).map(move |x| camera_ray(scene, x, y, PixelSampler::new(scene.settings.seed, x, y).sample(0)))
            })
            .collect()
    })
}

/// [`camera_rays`] made and dropped (their directions summed), so that what is timed is
/// their making, not the writing of a 20 MB list.
fn camera_cost(scene: &Scene, pool: &rayon::ThreadPool) -> f32 {
    let (w, h) = (scene.settings.width, scene.settings.height);
    pool.install(|| {
        (0..h)
            .into_par_iter()
            .map(|y| {
                (0..w)
                    .map(|x| {
                        let r = camera_ray(scene, x, y, PixelSampler::new(scene.settings.seed, x, y).sample(0));
                        r.d.x + r.o.y
                    })
                    .sum::<f32>()
            })
            .sum()
    })
}

fn primary_row(threads: usize, reps: usize) -> serde_json::Value {
    let scene = load("bunny.toml", |d| {
        d.lights.clear();
        d.render.max_depth = 0;
    });
    let pool = thread_pool(threads);
    let rays = camera_rays(&scene, &pool);
    let trace = || {
        pool.install(|| {
            rays.par_chunks(WIDTH as usize)
                .map(|row| {
                    let mut cost = TraversalCost::default();
                    row.iter()
                        .filter(|r| scene.intersect(r, f32::INFINITY, &mut cost).is_some())
                        .count()
                })
                .sum::<usize>()
        })
    };
    // The same rays as 8x8 pixel blocks, each block one packet (`Geometry::intersect_packet`;
    // the scene has no hit rules): the traversal the renderer does not use yet.
    let blocks = in_blocks(&rays, WIDTH as usize, HEIGHT as usize);
    let trace_packets = || {
        pool.install(|| {
            blocks
                .par_chunks(64 * 16)
                .map(|chunk| {
                    let mut out = vec![None; chunk.len()];
                    scene
                        .geometry
                        .intersect_packet(chunk, f32::INFINITY, &mut TraversalCost::default(), &mut out);
                    out.iter().filter(|h| h.is_some()).count()
                })
                .sum::<usize>()
        })
    };
    let (mut image_s, mut trace_s, mut camera_s, mut packet_s) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut hits = 0;
    for _ in 0..reps {
        let out = render(&scene, threads);
        assert_eq!(out.counters.primary, rays.len() as u64, "one camera ray a pixel");
        image_s.push(out.seconds);
        let start = Instant::now();
        hits = black_box(trace());
        trace_s.push(start.elapsed().as_secs_f64());
        let start = Instant::now();
        black_box(camera_cost(&scene, &pool));
        camera_s.push(start.elapsed().as_secs_f64());
        let start = Instant::now();
        assert_eq!(black_box(trace_packets()), hits, "packets hit what single rays hit");
        packet_s.push(start.elapsed().as_secs_f64());
    }
    // The depth view traces the same camera rays and shows 1 where they miss.
    let mut depth = scene.clone();
    depth.settings.view = View::Depth;
    let seen = render(&depth, threads)
        .film
        .linear_image()
        .iter()
        .filter(|v| v.x < 1.0)
        .count();
    assert_eq!(hits, seen, "the traversal's hits are the depth view's surface pixels");
    let (image, traversal, camera, packets) = (median(image_s), median(trace_s), median(camera_s), median(packet_s));
    let mrays = |s: f64| rays.len() as f64 / s / 1e6;
    let ratio = traversal / image;
    // What is neither traversal nor the camera rays: hit records, shading, the film, tiles.
    let rest = (image - traversal - camera).max(0.0);
    println!(
        "primary-only image (bunny, {threads} thread(s)): image {:.2} Mrays/s, traversal alone {:.2} Mrays/s (in 8x8 packets {:.2}): {ratio:.2}x (goal {PRIMARY_GOAL}x); of the image's time traversal {:.0}%, camera rays {:.0}%, the rest {:.0}%",
        mrays(image),
        mrays(traversal),
        mrays(packets),
        100.0 * traversal / image,
        100.0 * camera / image,
        100.0 * rest / image
    );
    json!({ "scene": "bunny", "threads": threads, "rays": rays.len(), "hits": hits,
        "image_seconds": image, "traversal_seconds": traversal, "camera_seconds": camera, "rest_seconds": rest,
        "image_mrays_per_second": mrays(image), "traversal_mrays_per_second": mrays(traversal),
        "packet_traversal_seconds": packets, "packet_traversal_mrays_per_second": mrays(packets),
        "ratio": ratio, "goal": PRIMARY_GOAL })
}

/// The rays of one pixel's path sample, as the path integrator traced them.
#[derive(Default)]
struct PathRays {
    /// Closest-hit queries: the camera ray and each bounce.
    closest: Vec<Ray>,
    /// Any-hit queries (shadow rays) with the distance each had to clear.
    shadow: Vec<(Ray, f32)>,
}

impl RayRecorder for PathRays {
    const ACTIVE: bool = true;
    fn begin(&mut self, branch: Branch, ray: &Ray, _depth: u32, _throughput: Vec3, _factor: f32) {
        assert!(matches!(branch, Branch::Primary | Branch::Bounce), "path mode");
        self.closest.push(*ray);
    }
    fn shadow(&mut self, s: &ShadowRecord) {
        self.shadow.push((s.ray, s.t_max));
    }
}

fn path_row(threads: usize, reps: usize) -> serde_json::Value {
    let scene = load("cornell_emissive.toml", |_| {});
    let pool = thread_pool(threads);
    let reference = render(&scene, threads);
    // Each pixel's path again, recorded; it must be the image's sample bit for bit.
    let (w, h) = (WIDTH, HEIGHT);
    let recorded: Vec<(u32, u32, PathRays)> = pool.install(|| {
        (0..w * h)
            .into_par_iter()
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let sample = PixelSampler::new(scene.settings.seed, x, y).sample(0);
                let ray = camera_ray(&scene, x, y, sample);
                let tracer = Tracer {
                    sample,
                    ..Tracer::new(&scene)
                };
                let mut rays = PathRays::default();
                let l = tracer.radiance_path_rec(&ray, &mut RayCounters::default(), &mut rays);
                if l.is_finite() {
                    let shown = reference.film.pixel(x, y).mean().expect("a finite sample");
                    assert_eq!(
                        l.to_array().map(f32::to_bits),
                        shown.to_array().map(f32::to_bits),
                        "pixel ({x}, {y})"
                    );
                }
                (x, y, rays)
            })
            .collect()
    });
    let closest: Vec<Ray> = recorded
        .iter()
        .flat_map(|(_, _, r)| r.closest.iter().copied())
        .collect();
    let shadow: Vec<(Ray, f32)> = recorded.iter().flat_map(|(_, _, r)| r.shadow.iter().copied()).collect();
    let c = reference.counters;
    assert_eq!(closest.len() as u64, c.primary + c.bounce, "closest-hit rays");
    assert_eq!(shadow.len() as u64, c.shadow, "shadow rays");
    // The 2D points the paths drew: the pixel position, then a BSDF and an emitter point at
    // every vertex.
    let points: Vec<(u32, u32, u32)> = recorded
        .iter()
        .map(|(x, y, r)| (*x, *y, 1 + 2 * r.closest.len() as u32))
        .collect();
    let traverse = || {
        pool.install(|| {
            let hits: usize = closest
                .par_chunks(4096)
                .map(|rays| {
                    let mut cost = TraversalCost::default();
                    rays.iter()
                        .filter(|r| scene.intersect(r, f32::INFINITY, &mut cost).is_some())
                        .count()
                })
                .sum();
            let blocked: usize = shadow
                .par_chunks(4096)
                .map(|rays| {
                    rays.iter()
                        .filter(|(r, t)| scene.occluded_skipping(r, *t, NO_INSTANCE))
                        .count()
                })
                .sum();
            (hits, blocked)
        })
    };
    let sample = || {
        pool.install(|| {
            points
                .par_chunks(WIDTH as usize)
                .map(|row| {
                    let mut acc = 0.0f32;
                    for &(x, y, n) in row {
                        let s = PixelSampler::new(scene.settings.seed, x, y).sample(0);
                        for dim in 0..n {
                            let (a, b) = s.dimension_2d(if dim == 0 { 0 } else { 2 + dim });
                            acc += a + b;
                        }
                    }
                    acc
                })
                .sum::<f32>()
        })
    };
    let (mut image_s, mut trace_s, mut sample_s) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..reps {
        image_s.push(render(&scene, threads).seconds);
        let start = Instant::now();
        black_box(traverse());
        trace_s.push(start.elapsed().as_secs_f64());
        let start = Instant::now();
        black_box(sample());
        sample_s.push(start.elapsed().as_secs_f64());
    }
    let (image, traversal, sampling) = (median(image_s), median(trace_s), median(sample_s));
    let shading = (image - traversal - sampling).max(0.0);
    let pixels = (w * h) as f64;
    let rays = (closest.len() + shadow.len()) as f64;
    println!(
        "path image (cornell_emissive, {threads} thread(s)): {:.2} Msamples/s, {:.2} Mrays/s; traversal {:.0}%, sampling {:.0}%, shading {:.0}%",
        pixels / image / 1e6,
        rays / image / 1e6,
        100.0 * traversal / image,
        100.0 * sampling / image,
        100.0 * shading / image
    );
    json!({ "scene": "cornell_emissive", "threads": threads, "samples": pixels, "rays": rays,
        "closest_rays": closest.len(), "shadow_rays": shadow.len(),
        "sample_points": points.iter().map(|p| p.2 as u64).sum::<u64>(),
        "image_seconds": image, "samples_per_second": pixels / image, "mrays_per_second": rays / image / 1e6,
        "traversal_seconds": traversal, "sampling_seconds": sampling, "shading_seconds": shading,
        "traversal_share": traversal / image, "sampling_share": sampling / image, "shading_share": shading / image })
}

fn main() {
    let reps = std::env::var("GLINT_BENCH_REPS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(5);
    let primary: Vec<_> = [1, 2].map(|t| primary_row(t, reps)).into();
    let path: Vec<_> = [1, 2].map(|t| path_row(t, reps)).into();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench");
    std::fs::create_dir_all(&dir).expect("target/bench");
    let out = dir.join("image_cost.json");
    let doc = json!({ "width": WIDTH, "height": HEIGHT, "primary": primary, "path": path });
    std::fs::write(&out, serde_json::to_string_pretty(&doc).expect("json")).expect("write");
    println!("wrote {}", out.display());
}
