//! `glint render`: load, build, trace, write the image and optional statistics.

use super::{CliError, RenderArgs};
use crate::scene::{SceneBuilder, SceneSource};
use crate::scene_desc::SceneError;
use crate::tracer::RayCounters;
use crate::tracer::render::{RenderOptions, render_image};
use serde::Serialize;
use std::io::{IsTerminal, Write};
use std::path::Path;
use std::time::Instant;

/// The `--stats` JSON document.
#[derive(Clone, Debug, Serialize)]
pub struct RenderStatsJson {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub threads: usize,
    pub seed: u64,
    /// `whitted` or `path`.
    pub integrator: &'static str,
    /// Tracing only.
    pub render_seconds: f64,
    /// Reading the scene and its meshes.
    pub load_seconds: f64,
    pub accel_build_seconds: f64,
    pub triangles: usize,
    pub rays: RaysJson,
    pub total_rays: u64,
    pub mrays_per_second: f64,
    pub nonfinite_samples: u64,
    pub wrong_side_fixes: u64,
    pub samples: u64,
    pub warnings: Vec<String>,
    /// The render against `--reference` (absent without it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<super::CompareJson>,
}

#[derive(Clone, Debug, Serialize)]
pub struct RaysJson {
    pub primary: u64,
    pub shadow: u64,
    pub reflection: u64,
    pub refraction: u64,
    /// Path mode's bounce rays (BSDF samples a path continues along); 0 in Whitted mode.
    pub bounce: u64,
}

impl From<&RayCounters> for RaysJson {
    fn from(c: &RayCounters) -> Self {
        Self {
            primary: c.primary,
            shadow: c.shadow,
            reflection: c.reflection,
            refraction: c.refraction,
            bounce: c.bounce,
        }
    }
}

/// Runs `glint render`; returns the statistics it printed or wrote.
pub fn run_render(a: &RenderArgs) -> Result<RenderStatsJson, CliError> {
    let load_start = Instant::now();
    let (mut desc, source) = SceneSource::read(&a.scene)?;
    if let Some(w) = a.width {
        desc.render.width = w;
    }
    if let Some(h) = a.height {
        desc.render.height = h;
    }
    if let Some(s) = a.spp {
        desc.render.spp = s;
    }
    if let Some(s) = a.seed {
        desc.render.seed = s;
    }
    if let Some(e) = a.exposure_ev {
        desc.render.exposure_ev = e;
    }
    if let Some(t) = a.adaptive_threshold {
        desc.render.adaptive_threshold = t;
    }
    if let Some(n) = a.adaptive_min_spp {
        desc.render.adaptive_min_spp = n;
    }
    if let Some(r) = a.adaptive_radius {
        desc.render.adaptive_radius = r;
    }
    if let Some(i) = a.integrator {
        desc.render.integrator = i;
    }
    if let Some(v) = a.view {
        desc.render.view = v;
    }
    // Fail before loading meshes and tracing if the outputs cannot be written.
    check_writable(&a.output)?;
    if let Some(stats) = &a.stats {
        check_writable(stats)?;
    }
    let show_progress = !a.quiet && std::io::stderr().is_terminal();
    let mut builder = SceneBuilder::default();
    if show_progress {
        builder.load_progress = Some(std::sync::Arc::new(|path: &std::path::Path, f: f64| {
            eprint!("\rloading {} {:3.0}%", path.display(), f * 100.0);
            if f >= 1.0 {
                eprintln!();
            }
        }));
    }
    let scene = builder
        .build(&desc, &source)
        .map_err(|e| resolution_override_error(a, e))?;
    let load_seconds = load_start.elapsed().as_secs_f64() - scene.geometry.build_seconds;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    let reference = match &a.reference {
        Some(p) => Some(super::compare_cmd::load_reference(
            p,
            scene.settings.width,
            scene.settings.height,
        )?),
        None => None,
    };
    let last = std::sync::Mutex::new(-1i64);
    let progress = |f: f64| {
        if !show_progress {
            return;
        }
        let pct = (f * 100.0) as i64;
        if let Ok(mut l) = last.lock()
            && pct != *l
        {
            *l = pct;
            let bar = "#".repeat((pct / 2) as usize);
            eprint!("\rrendering [{bar:<50}] {pct:3}%");
            let _ = std::io::stderr().flush();
        }
    };
    let opts = RenderOptions {
        threads: a.threads.unwrap_or(0),
        ..Default::default()
    };
    let out = render_image(&scene, &opts, &progress);
    if show_progress {
        eprintln!();
    }
    let s = &scene.settings;
    let linear = out.film.linear_image();
    crate::image_io::save_image(&a.output, &linear, s.width, s.height, s.exposure_ev)
        .map_err(|e| CliError::Output(e.to_string()))?;
    let c = &out.counters;
    let mut stats = RenderStatsJson {
        scene: a.scene.display().to_string(),
        width: s.width,
        height: s.height,
        spp: s.spp,
        threads: out.threads,
        seed: s.seed,
        integrator: s.integrator.name(),
        render_seconds: out.seconds,
        load_seconds: load_seconds.max(0.0),
        accel_build_seconds: scene.geometry.build_seconds,
        triangles: scene.triangle_count(),
        rays: RaysJson::from(c),
        total_rays: c.total_rays(),
        mrays_per_second: c.total_rays() as f64 / out.seconds.max(1e-9) / 1e6,
        nonfinite_samples: c.nonfinite_samples,
        wrong_side_fixes: c.wrong_side_fixes,
        samples: out.film.sample_counts().1,
        warnings: scene.warnings.clone(),
        reference: None,
    };
    if !a.quiet {
        eprintln!(
            "{}: {}x{} {} spp in {:.3} s on {} threads; rays: {} primary, {} shadow, {} reflection, {} refraction{}; {:.2} Mrays/s",
            a.output.display(),
            s.width,
            s.height,
            s.spp,
            out.seconds,
            out.threads,
            c.primary,
            c.shadow,
            c.reflection,
            c.refraction,
            if c.bounce > 0 {
                format!(", {} bounce", c.bounce)
            } else {
                String::new()
            },
            stats.mrays_per_second
        );
    }
    if let (Some(p), Some(r)) = (&a.reference, &reference) {
        // Measured as written: exposure applied (and clamped for an 8-bit reference).
        let shown = linear.iter().map(|c| *c * s.exposure_ev.exp2()).collect();
        stats.reference = Some(super::compare_cmd::reference_metrics(
            p, r, shown, s.width, s.height, a.quiet,
        )?);
    }
    if let Some(path) = &a.stats {
        let json = serde_json::to_string_pretty(&stats).map_err(|e| CliError::Output(e.to_string()))?;
        crate::atomic_file::write_atomically(path, json.as_bytes())
            .map_err(|e| CliError::Output(format!("{}: cannot write statistics: {e}", path.display())))?;
    }
    Ok(stats)
}

/// A resolution refused by the scene builder names the flags when they set it, not the
/// scene file's `[render]` table.
fn resolution_override_error(a: &RenderArgs, e: SceneError) -> CliError {
    match &e {
        SceneError::Field { field, message, .. }
            if (field == "render.width" || field == "render.height") && (a.width.is_some() || a.height.is_some()) =>
        {
            super::args::usage("render", format!("--width/--height: {message}"))
        }
        _ => CliError::from(e),
    }
}

/// Checks that `path` can be created or replaced: its folder exists and accepts a new file
/// (probed by creating and removing one, which also catches read-only file systems), and
/// `path` itself is not a folder.
fn check_writable(path: &Path) -> Result<(), CliError> {
    let fail = |why: String| {
        Err(CliError::Output(format!(
            "{}: cannot write here: {why}",
            path.display()
        )))
    };
    if path.is_dir() {
        return fail("it is a folder".into());
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return fail(format!("the folder {} does not exist", dir.display()));
    }
    let probe = dir.join(format!(".glint-write-probe-{}", std::process::id()));
    match std::fs::OpenOptions::new().write(true).create_new(true).open(&probe) {
        Ok(f) => {
            drop(f);
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        // A probe left by a killed run with the same process id proves the folder writable.
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(()),
        Err(e) => fail(format!("cannot create a file in {}: {e}", dir.display())),
    }
}
