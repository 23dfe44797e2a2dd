//! Time to error against Mitsuba 3, path integrator, on the five scenes of `tests/path_refs/`.
//!
//! For each scene: the error (relMSE against the committed 16384-spp reference) of Mitsuba's
//! 256-spp render, and the seconds Mitsuba's fastest CPU variant here (`llvm_ad_rgb`, its JIT
//! compile excluded: the script renders once to compile, then times a second render) takes
//! for it; then the seconds Glint needs to reach that same error, found by rendering at
//! doubling sample counts and interpolating log-log between the two that bracket it. Both run
//! in this process's run, on this machine, with every core (Glint on `THREADS` threads).
//! Glint is measured twice: sampling every pixel uniformly (as Mitsuba does), and with its
//! adaptive sampling at a threshold set from the target alone (half the per-pixel relative
//! error whose square is Mitsuba's relMSE), rendering at doubling maximum sample counts.
//!
//! Mitsuba is run through `scripts/mitsuba_path_refs.py --timing` with the Python named by
//! `GLINT_MITSUBA_PYTHON` (default `target/mitsuba-venv/bin/python`; see the script for its
//! setup). Without it the bench still measures Glint, against the 256-spp figures in
//! `tests/path_refs/manifest.json` (measured when the references were made; not the same run,
//! and the table says so).
//!
//! Validation: every Glint render is finite, its error falls as samples double, and by 2048
//! spp it is below Mitsuba's 256-spp error (a Glint that converged to something else would
//! never get there, and the bench fails), in both modes. Writes
//! `target/bench/path_vs_mitsuba.csv` (every render) and `target/bench/path_vs_mitsuba.json`
//! (the table).

use glint::compare::Image;
use glint::scene::{SceneBuilder, SceneSource};
use glint::tracer::render::{RenderOptions, render_image};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

const SCENES: [&str; 5] = [
    "cornell_emissive",
    "rough_metal_plastic",
    "sky_only_mesh",
    "envmap_sun",
    "glass_caustic",
];
const THREADS: usize = 2;
const MITSUBA_SPP: u32 = 256;
const MAX_SPP: u32 = 2048;

fn rel_mse(a: &[glam::Vec3], r: &[glam::Vec3]) -> f64 {
    let m = glint::compare::metrics(64, 64, a, r).expect("64x64 images");
    m.rel_mse
}

/// Mitsuba's 256-spp seconds and relMSE per scene: from a run of the script now, or from the
/// manifest (`fresh` false).
fn mitsuba_figures(root: &Path) -> (Vec<(f64, f64)>, bool) {
    let python = std::env::var_os("GLINT_MITSUBA_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target/mitsuba-venv/bin/python"));
    let ran = python.exists()
        && Command::new(&python)
            .arg("scripts/mitsuba_path_refs.py")
            .arg("--timing")
            .current_dir(root)
            .status()
            .is_ok_and(|s| s.success());
    let from_run = ran
        .then(|| std::fs::read_to_string(root.join("target/bench/mitsuba_path_times.json")).ok())
        .flatten()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok());
    if let Some(v) = from_run {
        let rows = v["renders"].as_array().cloned().unwrap_or_default();
        let figures: Option<Vec<(f64, f64)>> = SCENES
            .iter()
            .map(|s| {
                rows.iter()
                    .find(|r| r["scene"] == *s)
                    .and_then(|r| Some((r["seconds"].as_f64()?, r["rel_mse"].as_f64()?)))
            })
            .collect();
        if let Some(f) = figures {
            return (f, true);
        }
    }
    eprintln!(
        "Mitsuba not run here ({}): using the manifest's figures",
        python.display()
    );
    let manifest: Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("tests/path_refs/manifest.json")).expect("manifest.json"),
    )
    .expect("manifest JSON");
    let figures = SCENES
        .iter()
        .map(|s| {
            let runs = manifest["scenes"][*s]["independent"]
                .as_array()
                .expect("independent renders");
            let r = runs.iter().find(|r| r["spp"] == MITSUBA_SPP).expect("a 256-spp render");
            (
                r["seconds"].as_f64().expect("seconds"),
                r["rel_mse"].as_f64().expect("rel_mse"),
            )
        })
        .collect();
    (figures, false)
}

fn opts() -> RenderOptions {
    RenderOptions {
        threads: THREADS,
        ..Default::default()
    }
}

/// The seconds and mean samples per pixel `render` (given a sample count, returning the mean
/// samples per pixel taken, the seconds and the relMSE) needs to reach `target`: renders at
/// 8, 16, 32, ... spp until one is below it (and at least 64 spp), interpolated log-log
/// between the two that bracket it. Validated: the error falls, and reaches the target by
/// [`MAX_SPP`].
fn time_to_error(
    name: &str,
    threshold: f32,
    target: f64,
    render: &mut dyn FnMut(u32) -> (f64, f64, f64),
) -> (f64, f64) {
    let mut points: Vec<(f64, f64, f64)> = Vec::new();
    let mut spp = 8;
    while spp <= MAX_SPP {
        let p = render(spp);
        points.push(p);
        if p.2 < target && spp >= 64 {
            break;
        }
        spp *= 2;
    }
    let (_, _, last) = *points.last().expect("renders");
    assert!(
        points[0].2 > last,
        "{name} (adaptive {threshold}): error did not fall with samples"
    );
    assert!(
        last < target,
        "{name} (adaptive {threshold}): Glint at {MAX_SPP} spp ({last:.2e}) never reached Mitsuba's {MITSUBA_SPP}-spp error {target:.2e}"
    );
    let k = points.iter().position(|p| p.2 < target).expect("a render below");
    if k == 0 {
        return (points[0].1, points[0].0);
    }
    let (a, b) = (points[k - 1], points[k]);
    let f = (target.ln() - a.2.ln()) / (b.2.ln() - a.2.ln());
    let lerp = |x: f64, y: f64| (x.ln() + f * (y.ln() - x.ln())).exp();
    (lerp(a.1, b.1), lerp(a.0, b.0))
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let refs = root.join("tests/path_refs");
    let (mitsuba, fresh) = mitsuba_figures(root);
    let mut csv = String::from("scene,adaptive_threshold,spp,mean_spp,seconds,rel_mse\n");
    println!(
        "{:<20} {:>12} {:>12} | {:>16} | {:>8} | {:>16} | {:>8}   (64x64, Glint on {THREADS} threads; Mitsuba {})",
        "scene",
        "mitsuba s",
        "its relMSE",
        "glint s (spp)",
        "speedup",
        "adaptive s (spp)",
        "speedup",
        if fresh {
            "llvm_ad_rgb, this run"
        } else {
            "figures from manifest.json"
        }
    );
    let (mut speedups, mut adaptive_speedups) = (Vec::new(), Vec::new());
    let mut rows = Vec::new();
    for (name, &(m_seconds, m_err)) in SCENES.iter().zip(&mitsuba) {
        let file = refs.join(format!("{name}.toml"));
        let (mut desc, src) = SceneSource::read(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let reference = Image::load(&refs.join(format!("{name}_ref.exr"))).expect("reference EXR");
        let mut builder = SceneBuilder::default();
        // Warm-up: the scene's caches and the thread pool, as Mitsuba's compile run.
        desc.render.spp = 1;
        render_image(&builder.build(&desc, &src).expect("scene"), &opts(), &|_| {});
        let mut run = |threshold: f32, csv: &mut String| {
            desc.render.adaptive_threshold = threshold;
            time_to_error(name, threshold, m_err, &mut |spp| {
                desc.render.spp = spp;
                desc.render.seed = 11;
                let scene = builder.build(&desc, &src).expect("scene");
                let start = Instant::now();
                let out = render_image(&scene, &opts(), &|_| {});
                let seconds = start.elapsed().as_secs_f64();
                let img = out.film.linear_image();
                assert!(img.iter().all(|c| c.is_finite()), "{name}: non-finite pixels");
                let e = rel_mse(&img, &reference.pixels);
                let mean_spp = out.film.sample_counts().1 as f64 / img.len() as f64;
                let _ = writeln!(csv, "{name},{threshold},{spp},{mean_spp:.2},{seconds:.6},{e:.6e}");
                (mean_spp, seconds, e)
            })
        };
        let (t, s) = run(0.0, &mut csv);
        // Adaptive sampling asks each pixel for a relative error; half the one whose square
        // is Mitsuba's relMSE leaves room for the pixels that stop early by chance.
        let threshold = (m_err.sqrt() / 2.0) as f32;
        let (ta, sa) = run(threshold, &mut csv);
        speedups.push(m_seconds / t);
        adaptive_speedups.push(m_seconds / ta);
        rows.push(json!({ "scene": name, "mitsuba_seconds": m_seconds, "mitsuba_rel_mse": m_err,
            "mitsuba_spp": MITSUBA_SPP, "glint_seconds": t, "glint_spp": s, "speedup": m_seconds / t,
            "adaptive_threshold": threshold, "glint_adaptive_seconds": ta, "glint_adaptive_spp": sa,
            "adaptive_speedup": m_seconds / ta,
            "glint_threads": THREADS, "mitsuba_source": if fresh { "llvm_ad_rgb, this run" } else { "manifest.json" } }));
        println!(
            "{name:<20} {m_seconds:>12.3} {m_err:>12.2e} | {:>16} | {:>7.2}x | {:>16} | {:>7.2}x",
            format!("{t:.3} ({s:.0})"),
            m_seconds / t,
            format!("{ta:.3} ({sa:.0})"),
            m_seconds / ta
        );
    }
    let geo_mean = |v: &[f64]| (v.iter().map(|s| s.ln()).sum::<f64>() / v.len() as f64).exp();
    let (geo, geo_adaptive) = (geo_mean(&speedups), geo_mean(&adaptive_speedups));
    println!("geometric mean speedup over Mitsuba: {geo:.2}x uniform, {geo_adaptive:.2}x adaptive");
    let dir = root.join("target/bench");
    std::fs::create_dir_all(&dir).expect("target/bench");
    std::fs::write(dir.join("path_vs_mitsuba.csv"), csv).expect("csv");
    let summary = json!({ "rows": rows, "geometric_mean_speedup": geo,
        "geometric_mean_adaptive_speedup": geo_adaptive });
    std::fs::write(
        dir.join("path_vs_mitsuba.json"),
        serde_json::to_string_pretty(&summary).expect("json"),
    )
    .expect("path_vs_mitsuba.json");
}
