//! Adaptive sampling's stopping rule: a pixel stops only when it and its neighbourhood have
//! converged; the decision reads the film as it was before the pass, so the image does not
//! depend on threads or tiles; and against a converged reference the neighbourhood rule
//! reaches an RMSE of 0.5/255 on glass edges with far fewer samples than uniform sampling.
//! Passes that read no neighbour write straight into the film, with the same bits.

use glam::Vec3;
use glint::scene::{RenderSettings, Scene, SceneBuilder, SceneSource};
use glint::tracer::Tracer;
use glint::tracer::film::{Film, PixelAccum, srgb_encode};
use glint::tracer::render::{
    FinishedTile, PassEnd, RenderOptions, apply_tile, converged, pass_in_place, render_image, run_pass, thread_pool,
    trace_tile,
};
use glint::tracer::schedule::{Pass, schedule};
use glint::tracer::tiles::{Tile, tiles_centre_first};
use glint::tracer::worker::{JobScope, RenderWorker, WorkerEvent};
use std::path::Path;
use std::sync::Arc;

const CAMERA: &str = "[camera]\nposition = [0.0, 0.0, 5.0]\nlook_at = [0.0, 0.0, 0.0]\n";

fn settings(threshold: f32, min_spp: u32, radius: u32) -> RenderSettings {
    let text = format!(
        "{CAMERA}[render]\nadaptive_threshold = {threshold}\nadaptive_min_spp = {min_spp}\nadaptive_radius = {radius}\n"
    );
    let scene = Scene::from_toml_str(&text, Path::new("adaptive.toml"), Path::new(".")).expect("scene");
    scene.settings
}

/// A 9x7 film whose pixels all took 8 identical samples (error 0), except `noisy`, whose
/// samples alternate between black and white.
fn film_with_noisy_pixel(noisy: (u32, u32)) -> Film {
    let mut film = Film::new(9, 7);
    for y in 0..7 {
        for x in 0..9 {
            let mut p = PixelAccum::default();
            for i in 0..8 {
                let v = if (x, y) == noisy { (i % 2) as f32 } else { 0.5 };
                p.add(Vec3::splat(v));
                p.taken += 1;
            }
            film.pixels[(y * 9 + x) as usize] = p;
        }
    }
    film
}

fn unconverged(s: &RenderSettings, film: &Film) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for y in 0..film.height {
        for x in 0..film.width {
            if !converged(s, film, x, y) {
                out.push((x, y));
            }
        }
    }
    out
}

#[test]
fn a_pixel_keeps_sampling_while_a_neighbour_within_the_radius_has_not_converged() {
    let film = film_with_noisy_pixel((4, 3));
    assert_eq!(unconverged(&settings(0.01, 4, 0), &film), vec![(4, 3)]);
    let r1 = unconverged(&settings(0.01, 4, 1), &film);
    let square = |r: u32| {
        let mut v = Vec::new();
        for y in 3 - r..=3 + r {
            for x in 4 - r..=4 + r {
                v.push((x, y));
            }
        }
        v
    };
    assert_eq!(r1, square(1));
    assert_eq!(unconverged(&settings(0.01, 4, 2), &film), square(2));
    // At the image border the neighbourhood is clipped, not wrapped.
    let corner = film_with_noisy_pixel((0, 0));
    assert_eq!(
        unconverged(&settings(0.01, 4, 1), &corner),
        vec![(0, 0), (1, 0), (0, 1), (1, 1)]
    );
    // A neighbour below the minimum sample count also keeps its neighbours going.
    let mut young = film_with_noisy_pixel((100, 100));
    assert!(unconverged(&settings(0.01, 4, 1), &young).is_empty());
    young.pixels[0].taken = 3;
    assert_eq!(
        unconverged(&settings(0.01, 4, 1), &young),
        vec![(0, 0), (1, 0), (0, 1), (1, 1)]
    );
    // Threshold 0: adaptive sampling off, nothing ever stops.
    assert_eq!(unconverged(&settings(0.0, 4, 1), &film).len(), 63);
}

#[test]
fn the_radius_is_a_validated_scene_key() {
    let err = Scene::from_toml_str(
        &format!("{CAMERA}[render]\nadaptive_radius = 9\n"),
        Path::new("wide.toml"),
        Path::new("."),
    )
    .expect_err("radius 9 is refused");
    let text = err.to_string();
    assert!(
        text.contains("render.adaptive_radius") && text.contains("wide.toml"),
        "{text}"
    );
    assert_eq!(settings(0.01, 4, 8).adaptive_radius, 8);
}

fn shipped(name: &str, width: u32, spp: u32, seed: u64) -> (glint::scene_desc::SceneDesc, SceneSource) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name);
    let (mut d, s) = SceneSource::read(&path).expect("shipped scene");
    d.render.height = width * d.render.height / d.render.width;
    d.render.width = width;
    d.render.spp = spp;
    d.render.seed = seed;
    (d, s)
}

fn render(d: &glint::scene_desc::SceneDesc, s: &SceneSource, threads: usize, tile_size: u32) -> (Vec<Vec3>, u64) {
    let scene = SceneBuilder::default().build(d, s).expect("scene builds");
    let out = render_image(
        &scene,
        &RenderOptions {
            threads,
            tile_size,
            ..Default::default()
        },
        &|_| {},
    );
    (out.film.linear_image(), out.film.sample_counts().1)
}

#[test]
fn adaptive_images_are_identical_for_any_thread_count_and_tile_size() {
    let (mut d, s) = shipped("spheres.toml", 64, 16, 3);
    d.render.adaptive_threshold = 0.005;
    d.render.adaptive_min_spp = 2;
    d.render.adaptive_radius = 1;
    let (one, samples) = render(&d, &s, 1, 32);
    // Some pixels stopped and some went to the end, so tile borders cut through both.
    let pixels = (d.render.width * d.render.height) as u64;
    assert!(samples < pixels * 16 && samples > pixels * 2, "{samples} samples");
    for (threads, tile) in [(2, 32), (3, 7), (2, 1), (1, 13)] {
        let (img, n) = render(&d, &s, threads, tile);
        assert_eq!(n, samples, "{threads} threads, tile {tile}");
        assert!(
            img.iter()
                .zip(&one)
                .all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits)),
            "{threads} threads, tile {tile}: image differs"
        );
    }
}

fn accum_bits(film: &Film) -> Vec<[u64; 7]> {
    let b = |p: &PixelAccum| {
        let [r, g, bl] = p.sum.to_array().map(f64::to_bits);
        [
            r,
            g,
            bl,
            p.sum_lum_sq.to_bits(),
            p.sum_lum_odd.to_bits(),
            p.valid as u64,
            p.taken as u64,
        ]
    };
    film.pixels.iter().map(b).collect()
}

/// `run_pass` writes the passes that read no neighbour straight into the film, and buffers
/// the others (whose convergence test reads the film as it was before the pass): after every
/// pass of the viewer's schedule its film is the one-tile-at-a-time reference film
/// (`trace_tile`, then `apply_tile`) bit for bit, with tiles that do and do not align with the
/// coarse blocks.
#[test]
fn passes_written_in_place_give_the_buffered_films_bits() {
    let (mut d, s) = shipped("spheres.toml", 72, 16, 9);
    d.render.adaptive_threshold = 0.005;
    d.render.adaptive_min_spp = 4;
    d.render.adaptive_radius = 1;
    let scene = SceneBuilder::default().build(&d, &s).expect("scene builds");
    let (w, h) = (scene.settings.width, scene.settings.height);
    let tracer = Tracer::new(&scene);
    let passes = schedule(16, true);
    let in_place: Vec<bool> = passes.iter().map(|&p| pass_in_place(&scene.settings, p)).collect();
    // The previews and the 1, 2 and 4 spp passes (up to adaptive_min_spp); 8 and 16 buffered.
    assert_eq!(in_place, [true, true, true, true, true, true, true, false, false]);
    let pool = thread_pool(2);
    for tile_size in [16u32, 13] {
        let tiles = tiles_centre_first(w, h, tile_size);
        let (mut film, mut reference) = (Film::new(w, h), Film::new(w, h));
        for &pass in &passes {
            let shown = std::sync::atomic::AtomicU64::new(0);
            let on_tile = |t: &FinishedTile| {
                shown.fetch_add(t.samples, std::sync::atomic::Ordering::Relaxed);
                true
            };
            let report = pool.install(|| run_pass(&tracer, &mut film, &tiles, pass, &|| true, None, &on_tile));
            assert!(matches!(report.end, PassEnd::Done), "{pass:?}: {:?}", report.end);
            let mut samples = 0;
            let results: Vec<_> = tiles
                .iter()
                .map(|&t| trace_tile(&tracer, &reference, t, pass, &|| true, None).expect("not stopped"))
                .collect();
            for r in &results {
                apply_tile(&mut reference, r);
                samples += r.samples;
            }
            assert_eq!(report.samples, samples, "{pass:?}, tile {tile_size}");
            assert_eq!(shown.into_inner(), samples, "every tile shown once");
            assert!(
                accum_bits(&film) == accum_bits(&reference),
                "{pass:?}, tile {tile_size}: the film differs"
            );
        }
        // Adaptive sampling stopped some pixels, in the buffered passes.
        let (fewest, total) = film.sample_counts();
        assert!(fewest < 16 && total > (w * h) as u64 * 4, "{fewest} {total}");
    }
}

/// A pass stopped by `keep_going` or by its observer reports it, with the rays of the tiles
/// that finished; a film split into tiles covers every pixel once.
#[test]
fn a_stopped_pass_says_so() {
    let (d, s) = shipped("spheres.toml", 48, 1, 1);
    let scene = SceneBuilder::default().build(&d, &s).expect("scene builds");
    let (w, h) = (scene.settings.width, scene.settings.height);
    let tracer = Tracer::new(&scene);
    let tiles = tiles_centre_first(w, h, 8);
    let mut film = Film::new(w, h);
    for (k, view) in film.split_tiles(&tiles).iter_mut().enumerate() {
        let t = view.tile;
        for y in t.y0..t.y1 {
            for p in view.row_mut(y).iter_mut().take(t.width() as usize) {
                p.taken += k as u32 + 1;
            }
        }
    }
    for y in 0..h {
        for x in 0..w {
            let k = tiles
                .iter()
                .position(|t| (t.x0..t.x1).contains(&x) && (t.y0..t.y1).contains(&y));
            assert_eq!(film.pixel(x, y).taken, k.expect("covered") as u32 + 1, "({x}, {y})");
        }
    }
    let pass = Pass::Samples { target: 1 };
    let pool = thread_pool(2);
    let polls = std::sync::atomic::AtomicU64::new(0);
    let keep_going = || polls.fetch_add(1, std::sync::atomic::Ordering::Relaxed) < 20;
    film.reset(w, h);
    let report = pool.install(|| run_pass(&tracer, &mut film, &tiles, pass, &keep_going, None, &|_| true));
    assert!(matches!(report.end, PassEnd::Stopped), "{:?}", report.end);
    assert!(report.samples < (w * h) as u64, "{}", report.samples);
    let shown_once = std::sync::atomic::AtomicBool::new(false);
    let stop_after_one = |_: &FinishedTile| !shown_once.swap(true, std::sync::atomic::Ordering::Relaxed);
    film.reset(w, h);
    let report = pool.install(|| run_pass(&tracer, &mut film, &tiles, pass, &|| true, None, &stop_after_one));
    assert!(matches!(report.end, PassEnd::Stopped), "{:?}", report.end);
    film.reset(w, h);
    let report = pool.install(|| run_pass(&tracer, &mut film, &tiles, pass, &|| true, None, &|_| true));
    assert!(matches!(report.end, PassEnd::Done));
    assert_eq!(report.samples, (w * h) as u64);
    assert_eq!(report.counters.primary, (w * h) as u64);
}

#[test]
#[should_panic(expected = "must not overlap")]
fn overlapping_tiles_do_not_split_a_film() {
    let mut film = Film::new(8, 8);
    let tile = |x0, x1| Tile { x0, y0: 0, x1, y1: 8 };
    film.split_tiles(&[tile(0, 5), tile(4, 8)]);
}

/// The viewer's worker (coarse previews first, tiles streamed as they finish, its own tile
/// size) stops the same pixels: its last pass shows the headless adaptive image bit for bit.
#[test]
fn the_viewer_worker_streams_the_headless_adaptive_image() {
    let (mut d, s) = shipped("spheres.toml", 64, 16, 5);
    d.render.adaptive_threshold = 0.005;
    d.render.adaptive_min_spp = 2;
    let scene = Arc::new(SceneBuilder::default().build(&d, &s).expect("scene builds"));
    let (w, h) = (scene.settings.width, scene.settings.height);
    let headless = render_image(&scene, &RenderOptions::default(), &|_| {});
    let (_, samples) = headless.film.sample_counts();
    assert!(samples < (w * h * 16) as u64, "adaptive sampling stopped nothing");
    let mut worker = RenderWorker::spawn(Arc::new(|| {}));
    let options = RenderOptions {
        threads: 2,
        tile_size: 24,
        ..Default::default()
    };
    worker.submit(scene.clone(), options, JobScope::Full);
    let events = crate::support::worker_events::collect_until(&mut worker, crate::support::worker_events::converged);
    let mut image = vec![Vec3::splat(-1.0); (w * h) as usize];
    for e in &events {
        crate::support::worker_events::paint_tile(&mut image, w, e);
    }
    let expected: Vec<Vec3> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| headless.film.display_value(x, y))
        .collect();
    assert_eq!(image, expected);
    match events.last() {
        Some(WorkerEvent::Status(st)) => {
            let (stopped, total) = st.pixels_stopped.expect("counted with adaptive sampling");
            assert!(stopped > 0 && stopped < total, "{stopped} of {total}");
        }
        other => panic!("the last event is not a status: {other:?}"),
    }
}

/// Display-range RMSE (exposure 0, clamp, sRGB), as the convergence bench measures it.
fn display_rmse(a: &[Vec3], b: &[Vec3]) -> f64 {
    let q = |v: f32| srgb_encode(v.clamp(0.0, 1.0)) as f64;
    let se: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (0..3).map(|k| (q(x[k]) - q(y[k])).powi(2)).sum::<f64>())
        .sum();
    (se / (3 * a.len()) as f64).sqrt()
}

/// The glass-sphere scene is where a per-pixel rule fails: pixels at the glass edges whose
/// first samples agree by chance stop, and the error floors above 0.5/255. With the
/// neighbourhood rule the same threshold and minimum reach it, at a fraction of uniform's
/// samples.
#[test]
fn the_neighbourhood_rule_reaches_the_reference_on_glass_edges_with_fewer_samples() {
    let (d, s) = shipped("spheres.toml", 96, 256, 0x9e37_79b9);
    let (reference, _) = render(&d, &s, 0, 32);
    let (mut d, s) = shipped("spheres.toml", 96, 64, 0);
    let (uniform, uniform_samples) = render(&d, &s, 0, 32);
    d.render.adaptive_threshold = 0.002;
    d.render.adaptive_min_spp = 4;
    let mut run = |radius: u32| {
        d.render.adaptive_radius = radius;
        let (img, n) = render(&d, &s, 0, 32);
        (display_rmse(&img, &reference), n as f64 / uniform_samples as f64)
    };
    let (pixel_rule, _) = run(0);
    let (neighbourhood, share) = run(1);
    let uniform_rmse = display_rmse(&uniform, &reference);
    eprintln!(
        "uniform 64 spp: {:.3}/255; per-pixel rule: {:.3}/255; neighbourhood: {:.3}/255 at {:.0}% of the samples",
        uniform_rmse * 255.0,
        pixel_rule * 255.0,
        neighbourhood * 255.0,
        share * 100.0
    );
    assert!(
        neighbourhood < 0.5 / 255.0,
        "neighbourhood rule: {}/255",
        neighbourhood * 255.0
    );
    assert!(
        neighbourhood < pixel_rule,
        "the neighbourhood must beat the per-pixel rule"
    );
    assert!(share < 0.5, "adaptive took {:.0}% of uniform's samples", share * 100.0);
}
