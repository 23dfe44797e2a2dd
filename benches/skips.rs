//! Each shortcut on and off: render time and the image difference, on the default scene
//! (640x480, 4 spp, 2 threads; the merged meshes on the path-traced Cornell room). `tests/tracer/skips.rs` proves the same images are identical (or
//! within the stated tolerance) in the default `cargo test` run. Writes target/bench/skips.json.

use glam::Vec3;
use glint::scene::{Scene, SceneBuilder, SceneSource};
use glint::scene_desc::{SceneDesc, Shading};
use glint::tracer::integrator::Skips;
use glint::tracer::render::{RenderOptions, render_image};
use serde_json::json;
use std::path::Path;
use std::time::Instant;

fn build(d: &SceneDesc, s: &SceneSource, disable_sphere_linear: bool) -> Scene {
    let mut b = SceneBuilder::default();
    b.disable_sphere_linear = disable_sphere_linear;
    b.build(d, s).expect("builds")
}

/// Best-of-3 seconds, the image, total rays and samples.
fn run(scene: &Scene, skips: Skips) -> (f64, Vec<Vec3>, u64, u64) {
    let opts = RenderOptions {
        threads: 2,
        skips,
        ..RenderOptions::default()
    };
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..3 {
        let t = Instant::now();
        let o = render_image(scene, &opts, &|_| {});
        best = best.min(t.elapsed().as_secs_f64());
        out = Some(o);
    }
    let o = out.expect("ran");
    (
        best,
        o.film.linear_image(),
        o.counters.total_rays(),
        o.film.sample_counts().1,
    )
}

fn max_diff(a: &[Vec3], b: &[Vec3]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (*x - *y).abs().max_element())
        .fold(0.0, f32::max)
}

fn main() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.toml");
    let (mut d, s) = SceneSource::read(&path).expect("default scene");
    d.render.spp = 4;
    let scene = build(&d, &s, false);
    // "on" is re-measured next to every "off" so load changes on a shared machine hit both.
    let mut rows = Vec::new();
    println!(
        "{:<24} {:>9} {:>9} {:>8} {:>12} {:>12}   (default scene 640x480, 4 spp, 2 threads)",
        "skip", "on ms", "off ms", "saves", "rays off/on", "max |diff|"
    );
    let mut report = |name: &str, on: &(f64, Vec<Vec3>, u64, u64), off: &(f64, Vec<Vec3>, u64, u64)| {
        let diff = max_diff(&on.1, &off.1);
        println!(
            "{name:<24} {:>9.1} {:>9.1} {:>7.0}% {:>12.3} {:>12.2e}",
            on.0 * 1e3,
            off.0 * 1e3,
            (1.0 - on.0 / off.0) * 100.0,
            off.2 as f64 / on.2.max(1) as f64,
            diff
        );
        rows.push(json!({ "skip": name, "on_ms": on.0 * 1e3, "off_ms": off.0 * 1e3,
            "rays_on": on.2, "rays_off": off.2, "samples_on": on.3, "samples_off": off.3, "max_abs_diff": diff }));
    };
    for (name, skips) in [
        (
            "backfacing_shadow_rays",
            Skips {
                backfacing_shadow_rays: false,
                ..Skips::default()
            },
        ),
        (
            "zero_weight_branches",
            Skips {
                zero_weight_branches: false,
                ..Skips::default()
            },
        ),
        (
            "contribution_cutoff",
            Skips {
                contribution_cutoff: false,
                ..Skips::default()
            },
        ),
        (
            "plane_left_behind",
            Skips {
                plane_left_behind: false,
                ..Skips::default()
            },
        ),
    ] {
        let on = run(&scene, Skips::default());
        let off = run(&scene, skips);
        report(name, &on, &off);
    }
    let on = run(&scene, Skips::default());
    let off = run(&build(&d, &s, true), Skips::default());
    report("sphere_linear_test", &on, &off);
    let mut tree = SceneBuilder::default();
    tree.disable_instance_linear = true;
    let on = run(&scene, Skips::default());
    let off = run(&tree.build(&d, &s).expect("builds"), Skips::default());
    report("instance_linear_test", &on, &off);
    // The Cornell room (five untransformed meshes) through one merged BVH vs one by one.
    let room = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell_emissive.toml");
    let (mut dr, sr) = SceneSource::read(&room).expect("Cornell scene");
    (dr.render.width, dr.render.height, dr.render.spp) = (640, 480, 4);
    dr.render.adaptive_threshold = 0.0;
    let mut apart = SceneBuilder::default();
    apart.disable_instance_merge = true;
    let on = run(
        &SceneBuilder::default().build(&dr, &sr).expect("builds"),
        Skips::default(),
    );
    let off = run(&apart.build(&dr, &sr).expect("builds"), Skips::default());
    report("merged_meshes_cornell", &on, &off);
    // Flat floor (no interpolation) vs the same floor smooth-shaded.
    let mut ds = d.clone();
    for o in ds.objects.iter_mut().filter(|o| o.name.as_deref() == Some("floor")) {
        o.shading = Some(Shading::Smooth);
    }
    let on = run(&scene, Skips::default());
    let off = run(&build(&ds, &s, false), Skips::default());
    report("flat_no_interpolation", &on, &off);
    // Adaptive sampling at 32 spp with the convergence bench's threshold (0.008) and the scene
    // defaults for the minimum (4 spp) and the neighbourhood radius (1), vs uniform 32 spp.
    let mut du = d.clone();
    du.render.spp = 32;
    let mut da = du.clone();
    da.render.adaptive_threshold = 0.008;
    let (u, a) = (
        run(&build(&du, &s, false), Skips::default()),
        run(&build(&da, &s, false), Skips::default()),
    );
    report("adaptive_sampling_32spp", &a, &u);
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench");
    std::fs::create_dir_all(&dir).expect("target/bench");
    std::fs::write(
        dir.join("skips.json"),
        serde_json::to_string_pretty(&rows).expect("json"),
    )
    .expect("write");
}
