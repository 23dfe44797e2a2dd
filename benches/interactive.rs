//! Edit-to-image latency on the default scene at 1280x720 with 2 threads, through the public
//! tracer API the viewer's worker uses: rebuild the snapshot with `SceneBuilder` (which reuses
//! the cached geometry when no object changed), then run the progressive schedule
//! (`schedule(1, true)`: coarse 1/16, 1/8, 1/4, 1/2 previews, then full resolution at 1 spp;
//! the finer previews skipped, as the worker skips them, when the re-shading cache kept nearly
//! every value of the first) over `tiles_centre_first` with `run_pass`.
//!
//! Reports, per edit (`camera`, `material`, `light_color`, `light_move`), the median time from the edit to
//! the first coarse image and to the full-resolution 1-spp image. Validates that the
//! progressive film equals a headless `render_image` of the same scene bit for bit.
//! The same edits are then timed through the viewer's `RenderWorker` (display values and tile
//! events included; `worker_*` fields), whose streamed image must equal the headless one.
//! After an edit that deferred recording the re-shading cache (a camera move) the API path
//! runs the record pass the idle worker runs (untimed; `record_pass_ms`), and the worker's
//! timing waits for its `WorkerEvent::Idle`, so no timing shares the CPU with one.
//! Writes `target/bench/interactive.json`. `GLINT_BENCH_EDITS=material,camera` runs only
//! those rows (replacing them in the file, keeping its others), `GLINT_BENCH_REPS=N` sets the repetitions; `GLINT_BENCH_CACHED_ONLY=1` times only the re-shading API path (for profiling
//! it; the other columns then repeat the first run's figures); `GLINT_BENCH_SIZE=640x360`
//! renders another size (for profiling under callgrind; the targets are for 1280x720).

use glam::Vec3;
use glint::scene::{SceneBuilder, SceneSource};
use glint::scene_desc::SceneDesc;
use glint::tracer::film::Film;
use glint::tracer::integrator::Tracer;
use glint::tracer::render::{PassEnd, RenderOptions, record_pass, render_image, run_pass, thread_pool};
use glint::tracer::reshade::{PrimaryCache, Reuse};
use glint::tracer::schedule::{COARSE_BLOCKS, Pass, finer_previews_pay, schedule};
use glint::tracer::tiles::{tile_blocks, tiles_centre_first};
use glint::tracer::worker::{JobScope, RenderWorker, WorkerEvent};
use serde_json::json;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;
use std::time::Instant;

const THREADS: usize = 2;

thread_local! {
    /// Rays traced by the API path since the last reset.
    static RAYS: std::cell::RefCell<glint::tracer::RayCounters> = std::cell::RefCell::new(Default::default());
    /// Snapshot rebuild times of the runs so far (part of both reported latencies).
    static BUILD_MS: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
    /// Record passes run after the edits so far (untimed in the latencies).
    static RECORD_MS: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// (ms to first coarse image, ms to full resolution); the image is left in `film`, which is
/// reused between edits as the viewer's worker reuses its film.
fn edit_to_image(
    builder: &mut SceneBuilder,
    desc: &SceneDesc,
    src: &SceneSource,
    pool: &rayon::ThreadPool,
    film: &mut Film,
    cache: Option<&mut PrimaryCache>,
) -> (f64, f64, Reuse) {
    let start = Instant::now();
    let scene = builder.build(desc, src).expect("scene builds");
    BUILD_MS.with(|b| b.borrow_mut().push(start.elapsed().as_secs_f64() * 1e3));
    let tracer = Tracer::new(&scene);
    let (w, h) = (scene.settings.width, scene.settings.height);
    // As the worker does: re-shade from the previous edit's primary hits where they still hold.
    let mut cache = cache;
    if let Some(c) = cache.as_deref_mut() {
        c.prepare(&scene, tracer.skips);
    }
    let cache_ref = cache.as_deref();
    // As the worker does: clear what the first (1/16) pass reads, the rest of the film after it.
    let first_block = COARSE_BLOCKS[0];
    pool.install(|| film.reset_grid(w, h, first_block));
    // The worker's tiles: `RenderOptions::tile_size`, and 4x that for the coarse passes.
    let size = RenderOptions::default().tile_size;
    let (tiles, coarse_tiles) = (tiles_centre_first(w, h, size), tiles_centre_first(w, h, 4 * size));
    let mut first_coarse = None;
    let mut skip_finer_previews = false;
    for pass in schedule(1, true) {
        if skip_finer_previews && matches!(pass, Pass::Coarse { .. }) {
            continue;
        }
        let tiles = if matches!(pass, Pass::Coarse { .. }) {
            &coarse_tiles
        } else {
            &tiles
        };
        let report = pool.install(|| run_pass(&tracer, film, tiles, pass, &|| true, cache_ref, &|_| true));
        assert!(matches!(report.end, PassEnd::Done), "not stopped");
        RAYS.with(|c| c.borrow_mut().add(&report.counters));
        if matches!(pass, Pass::Coarse { .. }) && first_coarse.is_none() {
            first_coarse = Some(start.elapsed().as_secs_f64() * 1e3);
            // As the worker does: the finer previews only when the cache did not keep nearly
            // every value the first one asked for.
            skip_finer_previews = cache_ref.is_some_and(|c| !finer_previews_pay(report.samples, c.reused().pixels));
            pool.install(|| film.clear_off_grid(first_block));
        }
    }
    let full = start.elapsed().as_secs_f64() * 1e3;
    let reuse = cache_ref.map_or(Reuse::default(), PrimaryCache::reused);
    // As the idle worker does after a camera move (untimed: the image is out): the record
    // pass that lets the next material or light edit re-shade.
    if let Some(c) = cache
        && c.resume_recording()
    {
        let c = &*c;
        let record_start = Instant::now();
        assert!(
            pool.install(|| record_pass(&tracer, &tiles, &|| true, c)),
            "not stopped"
        );
        RECORD_MS.with(|r| r.borrow_mut().push(record_start.elapsed().as_secs_f64() * 1e3));
    }
    (first_coarse.unwrap_or(full), full, reuse)
}

/// The same latencies through the viewer's [`RenderWorker`] (display values, tile events and
/// all): (ms to the first coarse pass's status, ms to the full-resolution pass's status, the
/// streamed full-resolution image, and the streamed first coarse image: kept only when
/// `keep_coarse`, since the copy is taken between the two timings).
fn edit_to_image_worker(
    builder: &mut SceneBuilder,
    desc: &SceneDesc,
    src: &SceneSource,
    worker: &mut RenderWorker,
    keep_coarse: bool,
) -> (f64, f64, Vec<Vec3>, Vec<Vec3>) {
    let start = Instant::now();
    let scene = Arc::new(builder.build(desc, src).expect("scene builds"));
    let (w, h) = (scene.settings.width, scene.settings.height);
    let opts = RenderOptions {
        threads: THREADS,
        ..RenderOptions::default()
    };
    let generation = worker.submit(scene, opts, JobScope::Full);
    let mut image = vec![Vec3::splat(f32::NAN); w as usize * h as usize];
    let mut first_coarse = None;
    let mut full = None;
    let mut coarse_image = Vec::new();
    loop {
        let e = worker.recv_timeout(Duration::from_secs(60)).expect("worker event");
        assert_eq!(e.generation(), generation, "no stale events");
        match e {
            // As the viewer does: coarse tiles arrive at anchor resolution and are expanded.
            WorkerEvent::Tile {
                tile, stride, pixels, ..
            } => {
                for (b, v) in tile_blocks(tile, stride).zip(pixels) {
                    for y in b.y0..b.y1 {
                        let at = y as usize * w as usize;
                        image[at + b.x0 as usize..at + b.x1 as usize].fill(v);
                    }
                }
            }
            WorkerEvent::Status(s) => {
                let ms = start.elapsed().as_secs_f64() * 1e3;
                if first_coarse.is_none() && keep_coarse {
                    coarse_image = image.clone();
                }
                first_coarse.get_or_insert(ms);
                if s.converged {
                    full = Some(ms);
                }
            }
            // After the record pass, if the edit deferred one: the next edit's timing must
            // not share the CPU with it.
            WorkerEvent::Idle { .. } => {
                let ms = full.expect("idle after the converged status");
                return (first_coarse.unwrap_or(ms), ms, image, coarse_image);
            }
            WorkerEvent::Error { message, .. } => panic!("worker failed: {message}"),
            WorkerEvent::Started { .. } => {}
        }
    }
}

/// The headless render of `d`, checked to be the progressive `film` bit for bit.
fn headless_render_of(
    builder: &mut SceneBuilder,
    d: &SceneDesc,
    src: &SceneSource,
    film: &Film,
    name: &str,
) -> glint::tracer::render::RenderOutput {
    let scene = builder.build(d, src).expect("scene");
    let opts = RenderOptions {
        threads: THREADS,
        ..RenderOptions::default()
    };
    let head = render_image(&scene, &opts, &|_| {});
    assert!(
        head.film.pixels == film.pixels,
        "{name}: progressive film differs from the headless render"
    );
    head
}

/// The path integrator after a camera move, on the emissive Cornell box: the same progressive
/// schedule (path mode keeps no re-shading cache), validated against the headless render.
fn path_camera_row(pool: &rayon::ThreadPool, reps: usize, width: u32, height: u32) -> serde_json::Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell_emissive.toml");
    let (mut desc, src) = SceneSource::read(&path).expect("Cornell scene");
    (desc.render.width, desc.render.height, desc.render.spp) = (width, height, 1);
    let mut builder = SceneBuilder::default();
    let mut film = Film::new(0, 0);
    edit_to_image(&mut builder, &desc, &src, pool, &mut film, None);
    let (mut coarse, mut full) = (Vec::new(), Vec::new());
    let mut d = desc.clone();
    for i in 0..reps {
        d = desc.clone();
        d.camera.position[0] += 0.01 * (i as f64 + 1.0);
        let (c, f, _) = edit_to_image(&mut builder, &d, &src, pool, &mut film, None);
        coarse.push(c);
        full.push(f);
    }
    headless_render_of(&mut builder, &d, &src, &film, "path camera");
    let (c, f) = (median(coarse), median(full));
    println!(
        "path camera (cornell_emissive, integrator = path): first coarse {c:.1} ms, full-res 1 spp {f:.1} ms (target 500 ms)"
    );
    json!({ "edit": "path_camera", "scene": "cornell_emissive", "first_coarse_ms": c, "full_res_ms": f,
        "width": width, "height": height, "threads": THREADS })
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let quick = std::env::var_os("GLINT_BENCH_QUICK").is_some();
    let reps = std::env::var("GLINT_BENCH_REPS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(if quick { 3 } else { 7 });
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.toml");
    let (mut desc, src) = SceneSource::read(&path).expect("default scene");
    let (width, height) = std::env::var("GLINT_BENCH_SIZE")
        .ok()
        .and_then(|s| {
            let (w, h) = s.split_once('x')?;
            Some((w.parse::<u32>().ok()?.max(16), h.parse::<u32>().ok()?.max(16)))
        })
        .unwrap_or((1280, 720));
    desc.render.width = width;
    desc.render.height = height;
    desc.render.spp = 1;
    let pool = thread_pool(THREADS);
    let mut builder = SceneBuilder::default();
    // Warm the mesh and geometry caches (the viewer has the scene loaded before any edit).
    let mut film = Film::new(0, 0);
    let mut cache = PrimaryCache::new();
    edit_to_image(&mut builder, &desc, &src, &pool, &mut film, Some(&mut cache));
    let mut worker = RenderWorker::spawn(Arc::new(|| {}));
    edit_to_image_worker(&mut builder, &desc, &src, &mut worker, false);

    type Edit = (&'static str, fn(&mut SceneDesc, usize));
    let edits: [Edit; 4] = [
        ("camera", |d, i| {
            d.camera.position[0] += 0.05 * (i as f64 + 1.0);
        }),
        ("material", |d, i| {
            let m = d
                .materials
                .iter_mut()
                .find(|m| m.name == "porcelain")
                .expect("porcelain");
            m.albedo = [0.2 + 0.05 * (i % 10) as f32, 0.3, 0.6];
        }),
        ("light_color", |d, i| {
            d.lights[0].color = [1.0, 0.95 - 0.03 * (i % 10) as f32, 0.85];
            d.lights[1].intensity = 0.8 + 0.05 * (i % 10) as f32;
        }),
        ("light_move", |d, i| {
            let p = d.lights[0].position.as_mut().expect("point light");
            p[1] += 0.02 * (i as f64 + 1.0);
        }),
    ];
    let mut rows = Vec::new();
    println!(
        "{:<11} {:>16} {:>14} {:>12} {:>18} {:>16} {:>16} {:>16}  from the cache   ({width}x{height}, {THREADS} threads, median of {reps})",
        "edit",
        "first coarse ms",
        "full-res ms",
        "rebuild ms",
        "worker coarse ms",
        "worker full ms",
        "no-cache coarse",
        "no-cache full",
    );
    // GLINT_BENCH_EDITS=material,light_color runs only those rows (for profiling).
    let only = std::env::var("GLINT_BENCH_EDITS").ok();
    let cached_only = std::env::var_os("GLINT_BENCH_CACHED_ONLY").is_some();
    for (name, edit) in edits {
        if only.as_deref().is_some_and(|o| !o.split(',').any(|e| e == name)) {
            continue;
        }
        let (mut coarse, mut full) = (Vec::new(), Vec::new());
        let (mut w_coarse, mut w_full, mut streamed) = (Vec::new(), Vec::new(), Vec::new());
        let mut streamed_coarse = Vec::new();
        let mut last = None;
        let mut reuse = Reuse::default();
        let (mut rays, mut plain_rays) = Default::default();
        let (mut plain_coarse, mut plain_full) = (Vec::new(), Vec::new());
        // Each row starts from the unedited scene, and each edit follows the previous one of
        // its kind, as when a slider is dragged in the viewer.
        edit_to_image(&mut builder, &desc, &src, &pool, &mut film, Some(&mut cache));
        edit_to_image_worker(&mut builder, &desc, &src, &mut worker, false);
        BUILD_MS.with(|b| b.borrow_mut().clear());
        RECORD_MS.with(|b| b.borrow_mut().clear());
        for i in 0..reps {
            let mut d = desc.clone();
            edit(&mut d, i);
            // The same edit without re-shading (before / after in the same time window); it
            // neither reads nor records the cache, so the edit below re-shades from the
            // previous edit's.
            if !cached_only || i == 0 {
                RAYS.with(|c| *c.borrow_mut() = Default::default());
                let (c, f, _) = edit_to_image(&mut builder, &d, &src, &pool, &mut film, None);
                plain_rays = RAYS.with(|c| *c.borrow());
                plain_coarse.push(c);
                plain_full.push(f);
            }
            RAYS.with(|c| *c.borrow_mut() = Default::default());
            let (c, f, r) = edit_to_image(&mut builder, &d, &src, &pool, &mut film, Some(&mut cache));
            rays = RAYS.with(|c| *c.borrow());
            reuse = r;
            coarse.push(c);
            full.push(f);
            if !cached_only || i + 1 == reps {
                let (c, f, image, coarse) = edit_to_image_worker(&mut builder, &d, &src, &mut worker, i + 1 == reps);
                w_coarse.push(c);
                w_full.push(f);
                streamed = image;
                streamed_coarse = coarse;
            }
            last = Some(d);
        }
        // Validation: the progressive film is the headless render, bit for bit.
        let d = last.expect("ran");
        let head = headless_render_of(&mut builder, &d, &src, &film, name);
        assert_eq!(film.sample_counts().0, 1, "{name}: every pixel has its sample");
        let reference = head.film.linear_image();
        assert!(
            streamed
                .iter()
                .zip(&reference)
                .all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits)),
            "{name}: the worker's streamed image differs from the headless render"
        );
        // The first coarse image shows each block's anchor's sample 0 (black if not finite),
        // which is the headless 1-spp render's sample there.
        let block = COARSE_BLOCKS[0];
        let anchor = |i: usize| {
            let (x, y) = (
                (i % width as usize) as u32 & !(block - 1),
                (i / width as usize) as u32 & !(block - 1),
            );
            head.film.pixel(x, y).mean().unwrap_or(Vec3::ZERO)
        };
        assert!(
            streamed_coarse.len() == reference.len()
                && streamed_coarse.iter().enumerate().all(|(i, v)| *v == anchor(i)),
            "{name}: the worker's first coarse image is not the anchors' values"
        );
        let (wc, wf) = (median(w_coarse), median(w_full));
        let (c, f) = (median(coarse), median(full));
        let b = median(BUILD_MS.with(|b| b.borrow().clone()));
        let records = RECORD_MS.with(|b| b.borrow().clone());
        let record_ms = (!records.is_empty()).then(|| median(records));
        let (pc, pf) = (median(plain_coarse), median(plain_full));
        let (reused_hits, reused_shadows, reused_pixels) = (reuse.hits, reuse.shadow_rays, reuse.pixels);
        let mut reuse = format!("{reused_pixels} pixels kept, {reused_hits} hits + {reused_shadows} shadow rays");
        if let Some(r) = record_ms {
            reuse += &format!("; record pass after it {r:.1} ms (idle, untimed)");
        }
        println!("{name:<11} {c:>16.1} {f:>14.1} {b:>12.2} {wc:>18.1} {wf:>16.1} {pc:>16.1} {pf:>16.1}  {reuse}");
        let show = |r: &glint::tracer::RayCounters| {
            format!(
                "primary {} shadow {} reflection {} refraction {}",
                r.primary, r.shadow, r.reflection, r.refraction
            )
        };
        // The counters count rays evaluated; those answered from the cache were not traced.
        let traced = rays.total_rays() - reused_hits - reused_shadows;
        println!(
            "            rays evaluated: {} of which {traced} traced (without re-shading: {})",
            show(&rays),
            show(&plain_rays)
        );
        rows.push(
            json!({ "edit": name, "first_coarse_ms": c, "full_res_ms": f, "snapshot_rebuild_ms": b,
            "worker_first_coarse_ms": wc, "worker_full_res_ms": wf,
            "no_reshade_first_coarse_ms": pc, "no_reshade_full_res_ms": pf, "reused_hits": reused_hits, "reused_shadow_rays": reused_shadows, "reused_pixels": reused_pixels,
            "rays_traced": traced, "no_reshade_rays_traced": plain_rays.total_rays(),
            "record_pass_ms": record_ms,
            "width": width, "height": height, "threads": THREADS }),
        );
    }
    println!("re-shading cache: {:.1} MB", cache.bytes() as f64 / 1e6);
    if only.as_deref().is_none_or(|o| o.split(',').any(|e| e == "path_camera")) {
        rows.push(path_camera_row(&pool, reps, width, height));
    }
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench");
    std::fs::create_dir_all(&dir).expect("target/bench");
    let out = dir.join("interactive.json");
    if only.is_some() {
        // A run of some rows replaces those rows in place and keeps the file's others, so
        // the report made from the file stays whole.
        let old: Vec<serde_json::Value> = std::fs::read_to_string(&out)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_default();
        let mut merged: Vec<serde_json::Value> = old
            .into_iter()
            .map(|o| rows.iter().find(|n| n["edit"] == o["edit"]).cloned().unwrap_or(o))
            .collect();
        let added: Vec<serde_json::Value> = rows
            .into_iter()
            .filter(|n| !merged.iter().any(|m| m["edit"] == n["edit"]))
            .collect();
        merged.extend(added);
        rows = merged;
    }
    std::fs::write(&out, serde_json::to_string_pretty(&rows).expect("json")).expect("write");
    println!("wrote {}", out.display());
}
