//! The render worker's protocol: the streamed image equals a headless render, stale
//! generations never follow a newer one, shutdown is prompt, a render-thread panic becomes an
//! error event.
//! (The memory soak is in `worker_soak.rs`: its own process, so RSS is its alone.)

use crate::support::worker_events::{collect_until, converged, paint_tile};

use glam::Vec3;
use glint::scene::{Scene, SceneBuilder, SceneSource};
use glint::scene_desc::parse_scene_str;
use glint::tracer::Pass;
use glint::tracer::render::{RenderOptions, render_image};
use glint::tracer::tiles::expand_tile;
use glint::tracer::worker::{JobScope, RenderWorker, WorkerEvent};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

fn scene(width: u32, height: u32, spp: u32, red: f32) -> Scene {
    let text = format!(
        r#"
[camera]
position = [0.0, 1.0, 6.0]
look_at = [0.0, 0.5, 0.0]
vfov_deg = 40.0
[render]
width = {width}
height = {height}
spp = {spp}
background = [0.1, 0.1, 0.2]
[[materials]]
name = "red"
albedo = [{red}, 0.1, 0.1]
[[materials]]
name = "mirror"
albedo = [0.2, 0.2, 0.2]
reflectivity = 0.7
[[lights]]
kind = "point"
position = [3.0, 5.0, 4.0]
intensity = 40.0
[[objects]]
kind = "sphere"
center = [-0.8, 0.5, 0.0]
radius = 0.7
material = "red"
[[objects]]
kind = "sphere"
center = [0.9, 0.6, -0.3]
radius = 0.8
material = "mirror"
"#
    );
    let desc = parse_scene_str(&text, Path::new("test.toml")).expect("scene parses");
    SceneBuilder::default()
        .build(&desc, &SceneSource::default())
        .expect("scene builds")
}

fn worker() -> (RenderWorker, Arc<AtomicU64>) {
    let wakes = Arc::new(AtomicU64::new(0));
    let w = wakes.clone();
    (
        RenderWorker::spawn(Arc::new(move || {
            w.fetch_add(1, Ordering::Relaxed);
        })),
        wakes,
    )
}

#[test]
fn streamed_tiles_assemble_the_headless_render() {
    let s = Arc::new(scene(72, 40, 4, 0.8));
    let (mut w, wakes) = worker();
    let g = w.submit(s.clone(), RenderOptions::default(), JobScope::Full);
    let events = collect_until(&mut w, converged);
    let mut image = vec![Vec3::splat(-1.0); 72 * 40];
    let mut passes_seen = Vec::new();
    for e in &events {
        assert_eq!(e.generation(), g);
        match e {
            WorkerEvent::Tile { .. } => paint_tile(&mut image, 72, e),
            WorkerEvent::Status(st) => passes_seen.push(st.pass),
            WorkerEvent::Error { message, .. } => panic!("unexpected error {message}"),
            WorkerEvent::Started { width, height, .. } => assert_eq!((*width, *height), (72, 40)),
            WorkerEvent::Idle { .. } => panic!("idle before the converged status"),
        }
    }
    assert_eq!(
        passes_seen,
        vec![
            Pass::Coarse { block: 16 },
            Pass::Coarse { block: 8 },
            Pass::Coarse { block: 4 },
            Pass::Coarse { block: 2 },
            Pass::Samples { target: 1 },
            Pass::Samples { target: 2 },
            Pass::Samples { target: 4 },
        ]
    );
    // Coarse samples are reused, so the progressive image is bit-identical to a headless one.
    let reference = render_image(&s, &RenderOptions::default(), &|_| {}).film.linear_image();
    assert_eq!(image, reference);
    assert!(wakes.load(Ordering::Relaxed) >= events.len() as u64);
    if let Some(WorkerEvent::Status(st)) = events.last() {
        assert_eq!((st.spp_reached, st.spp_target), (4, 4));
        assert!(st.mrays_per_s > 0.0);
    }
    // Converged: the worker says it is idle, and then sends nothing more.
    match w.recv_timeout(Duration::from_secs(60)) {
        Some(WorkerEvent::Idle { generation }) => assert_eq!(generation, g),
        other => panic!("expected the idle event, got {other:?}"),
    }
    assert!(w.recv_timeout(Duration::from_millis(300)).is_none());
    assert!(w.is_alive());
}

#[test]
fn coarse_tiles_arrive_at_anchor_resolution() {
    let s = Arc::new(scene(64, 32, 1, 0.8));
    let (mut w, _) = worker();
    w.submit(
        s.clone(),
        RenderOptions::default(),
        JobScope::PreviewOnly { finest_block: 4 },
    );
    let events = collect_until(&mut w, converged);
    // A preview anchor's sample is sample 0 of that pixel, which the headless 1-spp render
    // shows there.
    let reference = render_image(&s, &RenderOptions::default(), &|_| {}).film.linear_image();
    let mut strides = Vec::new();
    for e in &events {
        if let WorkerEvent::Tile {
            tile, stride, pixels, ..
        } = e
        {
            strides.push(*stride);
            let blocks = (tile.width().div_ceil(*stride) * tile.height().div_ceil(*stride)) as usize;
            assert_eq!(
                pixels.len(),
                blocks,
                "one value per {stride}x{stride} block of {tile:?}"
            );
            let shown = expand_tile(*tile, *stride, pixels);
            let tw = tile.width();
            for (i, p) in shown.iter().enumerate() {
                let (x, y) = (tile.x0 + i as u32 % tw, tile.y0 + i as u32 / tw);
                let anchor = (y & !(stride - 1)) * 64 + (x & !(stride - 1));
                assert_eq!(*p, reference[anchor as usize], "pass 1/{stride} pixel ({x}, {y})");
            }
        }
    }
    assert_eq!(
        strides,
        vec![16, 8, 4],
        "one tile per preview pass (coarse tiles are 4x the 32-pixel tile size)"
    );
}

#[test]
fn no_tile_of_an_older_generation_after_a_newer_one_starts() {
    let (mut w, _) = worker();
    let mut log = Vec::new();
    let mut generations = Vec::new();
    // Each edit lands while the previous generation is mid-pass.
    for i in 0..6 {
        let g = w.submit(
            Arc::new(scene(160, 120, 64, 0.2 + 0.1 * i as f32)),
            RenderOptions::default(),
            JobScope::Full,
        );
        generations.push(g);
        log.extend(collect_until(&mut w, |e| matches!(e, WorkerEvent::Tile { .. })));
    }
    log.extend(collect_until(&mut w, converged));
    let mut newest_started = 0;
    for e in &log {
        if let WorkerEvent::Started { generation, .. } = e {
            assert!(*generation > newest_started);
            newest_started = *generation;
        }
        assert!(
            e.generation() >= newest_started,
            "event of generation {} after generation {newest_started} started",
            e.generation()
        );
    }
    assert_eq!(newest_started, *generations.last().expect("submitted"));
    assert!(converged(log.last().expect("events")));
}

#[test]
fn shutdown_is_prompt_mid_render() {
    let (mut w, _) = worker();
    // Hours of work at this spp: only cancellation can end it.
    w.submit(
        Arc::new(scene(256, 256, 1 << 20, 0.8)),
        RenderOptions::default(),
        JobScope::Full,
    );
    collect_until(
        &mut w,
        |e| matches!(e, WorkerEvent::Status(s) if s.pass == Pass::Samples { target: 1 }),
    );
    let t = Instant::now();
    assert!(w.shutdown(Duration::from_secs(60)), "worker did not stop");
    println!("shutdown took {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
    assert!(!w.is_alive());
}

#[test]
fn render_thread_panic_becomes_an_error_event_and_the_worker_survives() {
    let (mut w, _) = worker();
    let mut broken = scene(64, 48, 2, 0.8);
    // Materials resolve through this table; emptying it makes the first hit index out of bounds.
    broken.slot_material.clear();
    let g = w.submit(Arc::new(broken), RenderOptions::default(), JobScope::Full);
    let events = collect_until(&mut w, |e| matches!(e, WorkerEvent::Error { .. }));
    match events.last() {
        Some(WorkerEvent::Error { generation, message }) => {
            assert_eq!(*generation, g);
            assert!(message.contains("panicked"), "{message}");
        }
        other => panic!("expected an error, got {other:?}"),
    }
    let g2 = w.submit(
        Arc::new(scene(64, 48, 2, 0.8)),
        RenderOptions::default(),
        JobScope::Full,
    );
    let events = collect_until(&mut w, converged);
    assert!(events.iter().all(|e| e.generation() == g2));
}
