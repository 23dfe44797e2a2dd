//! Memory of the render worker over thousands of edits: resident memory does not grow with
//! the number of generations, and no scene snapshot outlives the worker. In its own test
//! binary so the process's RSS belongs to this test alone.

#[path = "support/mod.rs"]
mod support;

use support::worker_events::{collect_until, converged};

use glint::scene::{Scene, SceneBuilder, SceneSource};
use glint::scene_desc::parse_scene_str;
use glint::tracer::render::RenderOptions;
use glint::tracer::worker::{JobScope, RenderWorker, WorkerEvent};
use std::path::Path;
use std::sync::Arc;

fn scene(width: u32, height: u32, spp: u32, red: f32) -> Scene {
    let text = format!(
        "[camera]\nposition = [0.0, 1.0, 6.0]\nlook_at = [0.0, 0.5, 0.0]\n\
         [render]\nwidth = {width}\nheight = {height}\nspp = {spp}\n\
         [[materials]]\nname = \"red\"\nalbedo = [{red}, 0.1, 0.1]\n\
         [[lights]]\nkind = \"point\"\nposition = [3.0, 5.0, 4.0]\nintensity = 40.0\n\
         [[objects]]\nkind = \"sphere\"\ncenter = [0.0, 0.5, 0.0]\nradius = 0.7\nmaterial = \"red\"\n"
    );
    let desc = parse_scene_str(&text, Path::new("soak.toml")).expect("scene parses");
    SceneBuilder::default()
        .build(&desc, &SceneSource::default())
        .expect("scene builds")
}

/// Resident set size in bytes (Linux).
fn rss_bytes() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

fn soak(edits: usize) {
    let mut w = RenderWorker::spawn(Arc::new(|| {}));
    let scenes: Vec<Arc<Scene>> = (0..8).map(|i| Arc::new(scene(96, 64, 8, 0.1 * i as f32))).collect();
    let mut baseline = None;
    let mut received = 0usize;
    for i in 0..edits {
        w.submit(
            scenes[i % scenes.len()].clone(),
            RenderOptions::default(),
            JobScope::Full,
        );
        // A client draining a few events per frame, as the viewer does.
        for _ in 0..4 {
            if w.try_recv().is_some() {
                received += 1;
            }
        }
        // Every so often the edit lands mid-render, as a slider drag does.
        if i % 25 == 0 {
            received += collect_until(&mut w, |e| matches!(e, WorkerEvent::Tile { .. })).len();
        }
        if i == edits / 10 {
            collect_until(&mut w, converged);
            baseline = rss_bytes();
        }
    }
    collect_until(&mut w, converged);
    let end = rss_bytes();
    println!("soak: {edits} edits, {received} events drained, rss {baseline:?} -> {end:?}");
    match (baseline, end) {
        // The per-generation state (film, tiles) is ~1 MB here; growth per edit would show
        // as hundreds of MB over thousands of edits.
        (Some(b), Some(e)) => assert!(e < b + 32 * 1024 * 1024, "rss grew from {b} to {e}"),
        // Without /proc the memory cannot be read: say so, unless told to go without.
        _ => assert!(
            std::env::var_os("GLINT_SKIP_RSS").is_some(),
            "cannot read /proc/self/statm, so the resident memory is not checked; \
             set GLINT_SKIP_RSS=1 to run the soak without that check"
        ),
    }
    // Sole owner again: the worker kept no snapshot of older generations.
    drop(w);
    for s in &scenes {
        assert_eq!(Arc::strong_count(s), 1);
    }
}

/// 3000 edits by default; a long soak sets the count:
/// `GLINT_SOAK_EDITS=100000 cargo test --release --test worker_soak`.
#[test]
fn memory_is_bounded_over_thousands_of_edits() {
    let edits = std::env::var("GLINT_SOAK_EDITS").ok().and_then(|n| n.parse().ok());
    soak(edits.unwrap_or(3000));
}
