//! Re-shading from cached hits (`tracer::reshade`): after an edit the image must be
//! bit-identical to a fresh render of the edited scene, the cache must actually answer what
//! did not change (after a light colour or intensity edit every pixel's kept value, after a
//! material edit the kept values of pixels that never see the material and the logged rays of
//! the rest, after a light move all but the moved light's shadow rays, after a camera move
//! nothing), and switching it off (`RenderOptions::reshade = false`) must give the same image.

use crate::support::worker_events::{collect_until, converged, paint_tile};

use glam::Vec3;
use glint::scene::{EditRevisions, Scene, SceneBuilder, SceneSource};
use glint::scene_desc::{SceneDesc, parse_scene_str};
use glint::tracer::film::Film;
use glint::tracer::integrator::Skips;
use glint::tracer::integrator::Tracer;
use glint::tracer::render::{RenderOptions, apply_tile, record_pass, record_tile, render_image, trace_tile};
use glint::tracer::reshade::{PrimaryCache, Reuse};
use glint::tracer::schedule::{Pass, schedule};
use glint::tracer::stats::RayCounters;
use glint::tracer::tiles::tiles_centre_first;
use glint::tracer::worker::{JobScope, RenderWorker, WorkerEvent};
use std::path::Path;
use std::sync::Arc;

const W: u32 = 96;
const H: u32 = 64;

/// A mirror ball, a glass ball, a smooth-shaded mesh with the terminator fix, a floor with a
/// little reflectivity, a point light, a directional light and a sphere (area) light.
fn desc() -> (SceneDesc, SceneSource) {
    let text = format!(
        r#"
[camera]
position = [0.0, 1.6, 6.0]
look_at = [0.0, 0.6, 0.0]
vfov_deg = 45.0
[render]
width = {W}
height = {H}
spp = 2
max_depth = 6
background = [0.1, 0.12, 0.2]
[[materials]]
name = "floor"
kind = "blinn_phong"
albedo = [0.4, 0.4, 0.37]
specular = [0.1, 0.1, 0.1]
shininess = 20.0
reflectivity = 0.15
[[materials]]
name = "mirror"
albedo = [0.9, 0.9, 0.9]
reflectivity = 0.85
[[materials]]
name = "glass"
albedo = [0.0, 0.0, 0.0]
transparency = 1.0
ior = 1.5
fresnel = true
[[materials]]
name = "clay"
kind = "blinn_phong"
albedo = [0.8, 0.3, 0.1]
specular = [0.4, 0.4, 0.4]
shininess = 60.0
[[lights]]
name = "key"
kind = "point"
position = [3.0, 5.0, 4.0]
color = [1.0, 0.95, 0.85]
intensity = 60.0
[[lights]]
name = "sun"
kind = "directional"
direction = [-0.4, -1.0, -0.6]
color = [0.7, 0.8, 1.0]
intensity = 0.6
[[lights]]
name = "bulb"
kind = "sphere"
position = [-3.0, 3.0, 2.0]
radius = 0.4
intensity = 20.0
[[objects]]
kind = "mesh"
path = "assets/floor.obj"
material = "floor"
shading = "flat"
scale = [10.0, 1.0, 10.0]
[[objects]]
kind = "mesh"
path = "assets/teapot.obj"
material = "clay"
shading = "smooth"
terminator_fix = true
scale = 0.3
translate = [0.0, 0.0, -0.8]
[[objects]]
kind = "sphere"
center = [-1.4, 0.7, 0.2]
radius = 0.7
material = "mirror"
[[objects]]
kind = "sphere"
center = [1.4, 0.6, 0.6]
radius = 0.6
material = "glass"
"#
    );
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("reshade_test.toml");
    let desc = parse_scene_str(&text, &file).expect("scene parses");
    let src = SceneSource {
        file,
        base_dir: Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf(),
        text: Some(text),
    };
    (desc, src)
}

fn material<'a>(d: &'a mut SceneDesc, name: &str) -> &'a mut glint::scene_desc::MaterialDesc {
    d.materials.iter_mut().find(|m| m.name == name).expect("material")
}

/// The worker's progressive schedule through the cache, as `RenderWorker` runs it, and the
/// rays it evaluated.
fn render_cached(scene: &Scene, cache: &PrimaryCache) -> (Film, RayCounters) {
    let tracer = Tracer::new(scene);
    let mut film = Film::new(W, H);
    let mut rays = RayCounters::default();
    let (tiles, coarse) = (tiles_centre_first(W, H, 32), tiles_centre_first(W, H, 128));
    for pass in schedule(scene.settings.spp, true) {
        let tiles = if matches!(pass, glint::tracer::Pass::Coarse { .. }) {
            &coarse
        } else {
            &tiles
        };
        let results: Vec<_> = tiles
            .iter()
            .map(|&t| trace_tile(&tracer, &film, t, pass, &|| true, Some(cache)).expect("not cancelled"))
            .collect();
        for r in &results {
            apply_tile(&mut film, r);
            rays.add(&r.counters);
        }
    }
    (film, rays)
}

fn fresh(scene: &Scene) -> Film {
    render_image(scene, &RenderOptions::default(), &|_| {}).film
}

/// The rays of every pixel's sample 0 (what the cache logs).
fn sample0_rays(scene: &Scene) -> RayCounters {
    let mut one = scene.clone();
    one.settings.spp = 1;
    render_image(&one, &RenderOptions::default(), &|_| {}).counters
}

struct Edited {
    film: Film,
    reference: Film,
    /// What the cache answered.
    reused: Reuse,
    /// Sample 0's rays in the edited scene.
    rays: RayCounters,
    /// Sample 0's rays the cached render evaluated (answered from the logs or traced).
    evaluated: RayCounters,
}

impl Edited {
    /// Closest hits and shadow rays of sample 0 that were traced.
    fn traced(&self) -> (u64, u64) {
        (
            closest_hits(&self.evaluated) - self.reused.hits,
            self.evaluated.shadow - self.reused.shadow_rays,
        )
    }
}

/// Renders `base`, then each of `edits` in turn, through the same cache; reports the last.
fn render_edits(base: SceneDesc, src: &SceneSource, edits: &[&dyn Fn(&mut SceneDesc)]) -> Edited {
    let mut builder = SceneBuilder::default();
    let mut cache = PrimaryCache::new();
    let s0 = builder.build(&base, src).expect("builds");
    assert!(!cache.prepare(&s0, Skips::default()), "nothing to keep at first");
    render_cached(&s0, &cache);
    assert_eq!(cache.reused(), Reuse::default());
    let mut edited = base.clone();
    let mut last = None;
    for edit in edits {
        edit(&mut edited);
        let s1 = builder.build(&edited, src).expect("builds");
        assert!(cache.prepare(&s1, Skips::default()), "same geometry: the logs are kept");
        last = Some((render_cached(&s1, &cache), s1));
    }
    let ((film, all), s1) = last.expect("one edit at least");
    let full = render_image(&s1, &RenderOptions::default(), &|_| {});
    let rays = sample0_rays(&s1);
    // Samples after the first are always traced: take them out of the cached render's count.
    let mut evaluated = all;
    for (e, (f, r)) in [
        (&mut evaluated.primary, (full.counters.primary, rays.primary)),
        (&mut evaluated.shadow, (full.counters.shadow, rays.shadow)),
        (&mut evaluated.reflection, (full.counters.reflection, rays.reflection)),
        (&mut evaluated.refraction, (full.counters.refraction, rays.refraction)),
    ] {
        *e -= f - r;
    }
    Edited {
        film,
        reference: full.film,
        reused: cache.reused(),
        rays,
        evaluated,
    }
}

/// Renders the base scene, then the edited one through the same cache.
fn edit_and_render(edit: impl Fn(&mut SceneDesc)) -> Edited {
    let (base, src) = desc();
    render_edits(base, &src, &[&edit])
}

/// At least 97% of `total`, and no more than it.
fn most(reused: u64, total: u64) -> bool {
    at_least(0.97, reused, total)
}

fn at_least(fraction: f64, reused: u64, total: u64) -> bool {
    reused <= total && reused as f64 >= fraction * total as f64
}

fn closest_hits(r: &RayCounters) -> u64 {
    r.primary + r.reflection + r.refraction
}

fn assert_same_bits(a: &Film, b: &Film, what: &str) {
    let differing = a.pixels.iter().zip(&b.pixels).filter(|(x, y)| x != y).count();
    assert_eq!(differing, 0, "{what}: {differing} pixels differ from a fresh render");
}

/// A material edit: the pixels that never see the material keep their values, the others
/// are re-shaded with most rays answered from their logs (not those of the deepest glass
/// trees past `MAX_LOGGED_WORDS`, which are common among the pixels that see the clay teapot
/// through or in a ball).
fn material_only(what: &str, e: &Edited) {
    assert_same_bits(&e.film, &e.reference, what);
    let pixels = (W * H) as u64;
    let Reuse {
        hits,
        shadow_rays,
        pixels: kept,
    } = e.reused;
    assert!(kept > 0 && kept < pixels, "{what}: {kept} of {pixels} pixels kept");
    assert_eq!(
        e.evaluated.primary,
        pixels - kept,
        "{what}: the other pixels were re-shaded"
    );
    assert!(hits >= pixels - kept, "{what}: their primary hits reused");
    assert!(
        at_least(0.93, hits, closest_hits(&e.evaluated)),
        "{what}: {hits} closest hits reused of {:?}",
        e.evaluated
    );
    assert!(
        at_least(0.93, shadow_rays, e.evaluated.shadow),
        "{what}: {shadow_rays} shadow rays reused of {:?}",
        e.evaluated
    );
    assert!(e.rays.reflection > 0 && e.rays.refraction > 0 && e.rays.shadow > 0);
}

/// An emission edit: every pixel keeps its value, re-resolved; nothing is traced or shaded.
fn emission_only(what: &str, e: &Edited) {
    assert_same_bits(&e.film, &e.reference, what);
    assert_eq!(e.reused.pixels, (W * H) as u64, "{what}: every pixel kept");
    assert_eq!(e.evaluated.total_rays(), 0, "{what}: no ray evaluated");
}

/// The pixels whose sample-0 primary ray hits material `name`, counted on the albedo view
/// with that material given a colour no other has.
fn primary_hits_of(name: &str) -> u64 {
    let (mut d, src) = desc();
    let marker = [0.123, 0.456, 0.789];
    let m = material(&mut d, name);
    m.albedo = marker;
    // What the albedo view shows of it (`tracer::views`).
    let weights = m.reflectivity + m.transparency;
    let marker = Vec3::from(marker) * (1.0 - weights).max(0.0) + Vec3::splat(weights);
    d.render.view = glint::scene_desc::View::Albedo;
    d.render.spp = 1;
    let scene = SceneBuilder::default().build(&d, &src).expect("builds");
    let film = fresh(&scene);
    film.pixels
        .iter()
        .filter(|p| p.mean().is_some_and(|v| v.abs_diff_eq(marker, 1e-6)))
        .count() as u64
}

/// The primary hit's diffuse albedo is factored out: an albedo edit keeps the pixels that
/// see the material only directly (the clay teapot has no reflection or refraction, so every
/// pixel whose primary ray hits it), re-resolved with the new albedo, which a specular edit
/// re-shades. Both are the fresh render.
#[test]
fn albedo_edit_keeps_the_pixels_that_see_the_material_only_directly() {
    let albedo = edit_and_render(|d| material(d, "clay").albedo = [0.2, 0.5, 0.9]);
    let specular = edit_and_render(|d| material(d, "clay").specular = [0.2, 0.2, 0.2]);
    material_only("clay albedo", &albedo);
    material_only("clay specular", &specular);
    let clay = primary_hits_of("clay");
    assert!(clay > 100, "the teapot fills part of the image: {clay} pixels");
    assert_eq!(
        albedo.reused.pixels - specular.reused.pixels,
        clay,
        "the albedo edit also keeps exactly the clay pixels"
    );
    // The floor reflects: its albedo edit keeps the pixels that see it directly but for the
    // ones whose reflection sees the floor again, in a ball (2399 of 2743 kept).
    let floor = edit_and_render(|d| material(d, "floor").albedo = [0.5, 0.3, 0.3]);
    material_only("floor albedo", &floor);
    let floor_specular = edit_and_render(|d| material(d, "floor").specular = [0.3, 0.3, 0.3]);
    let (direct, kept) = (
        primary_hits_of("floor"),
        floor.reused.pixels - floor_specular.reused.pixels,
    );
    assert!(
        direct > 1000 && at_least(0.8, kept, direct),
        "{kept} of the {direct} floor pixels kept"
    );
}

#[test]
fn material_colour_edit_is_the_fresh_render() {
    let e = edit_and_render(|d| material(d, "clay").albedo = [0.2, 0.5, 0.9]);
    material_only("material colour", &e);
}

/// Kept values remember which edit they were computed after: the clay pixels re-shaded after
/// the first edit are kept through the second (a mirror edit), and the mirror's are not.
#[test]
fn successive_material_edits_are_the_fresh_render() {
    let clay = |d: &mut SceneDesc| material(d, "clay").albedo = [0.2, 0.5, 0.9];
    let mirror = |d: &mut SceneDesc| material(d, "mirror").albedo = [0.9, 0.5, 0.2];
    let sun = |d: &mut SceneDesc| d.lights[1].color = [1.0, 0.5, 0.5];
    let (base, src) = desc();
    let e = render_edits(base.clone(), &src, &[&clay, &mirror, &sun]);
    emission_only("clay, mirror, then sun colour", &e);
    let e = render_edits(base, &src, &[&clay, &mirror]);
    material_only("clay, then mirror", &e);
}

#[test]
fn light_colour_edit_is_the_fresh_render() {
    emission_only(
        "light colour",
        &edit_and_render(|d| d.lights[0].color = [0.3, 1.0, 0.4]),
    );
}

/// Lights past the first `FACTORED_LIGHTS` are not factored: an edit of one re-shades every
/// pixel that sees a surface from its log, a colour edit of an earlier one keeps them all.
#[test]
fn lights_past_the_factored_ones_are_re_shaded() {
    use glint::tracer::radiance::FACTORED_LIGHTS;
    let (mut base, src) = desc();
    let sun = base.lights[1].clone();
    for i in 0..FACTORED_LIGHTS {
        let mut l = sun.clone();
        l.name = Some(format!("sun {i}"));
        l.intensity = 0.05;
        l.direction = Some([-0.4 + 0.1 * i as f32, -1.0, -0.6]);
        base.lights.push(l);
    }
    let last = base.lights.len() - 1;
    let e = render_edits(
        base.clone(),
        &src,
        &[&|d: &mut SceneDesc| d.lights[last].color = [1.0, 0.2, 0.2]],
    );
    assert_same_bits(&e.film, &e.reference, "last light's colour");
    assert_eq!(e.reused.pixels, background_pixels(), "only the background pixels kept");
    // With 11 lights a tree's many shadow rays can fill its log (`MAX_LOGGED_WORDS`).
    assert!(
        at_least(0.8, e.reused.shadow_rays, e.evaluated.shadow),
        "{:?} of {:?}",
        e.reused,
        e.evaluated
    );
    let e = render_edits(base, &src, &[&|d: &mut SceneDesc| d.lights[0].color = [1.0, 0.2, 0.2]]);
    emission_only("first light's colour", &e);
}

#[test]
fn light_intensity_edit_is_the_fresh_render() {
    let e = edit_and_render(|d| {
        d.lights[1].intensity = 1.7;
        d.lights[2].intensity = 5.0;
    });
    emission_only("light intensity", &e);
}

#[test]
fn mirror_and_weight_edits_retrace_their_branches() {
    let e = edit_and_render(|d| material(d, "mirror").albedo = [0.9, 0.5, 0.2]);
    material_only("mirror colour", &e);
    // Weights change the trees: the floor's mirror branch goes, the mirror's local term
    // grows. Rays are answered only up to where a tree differs from its log.
    let e = edit_and_render(|d| {
        material(d, "mirror").reflectivity = 0.5;
        material(d, "floor").reflectivity = 0.0;
    });
    assert_same_bits(&e.film, &e.reference, "mirror and floor reflectivity");
    let Reuse { hits, pixels, .. } = e.reused;
    assert!(
        hits + pixels >= (W * H) as u64 && hits <= closest_hits(&e.evaluated),
        "{:?} of {:?}",
        e.reused,
        e.evaluated
    );
    // The glass turns partly opaque: its local shading now needs shadow rays it never
    // traced, and its tree changes from there.
    let e = edit_and_render(|d| {
        let g = material(d, "glass");
        g.transparency = 0.3;
        g.albedo = [0.6, 0.6, 0.2];
    });
    assert_same_bits(&e.film, &e.reference, "glass made partly opaque");
    let Reuse { hits, pixels, .. } = e.reused;
    assert!(
        hits + pixels >= (W * H) as u64 && hits < closest_hits(&e.evaluated),
        "{:?} of {:?}",
        e.reused,
        e.evaluated
    );
    assert!(e.traced().1 > 0, "the new shadow rays are traced");
}

/// Pixels whose sample 0 is exactly the background colour in a fresh 1-spp render of the
/// test scene (their primary ray sees nothing; no edit here moves the camera or geometry).
fn background_pixels() -> u64 {
    let (mut d, src) = desc();
    d.render.spp = 1;
    let scene = SceneBuilder::default().build(&d, &src).expect("builds");
    let background = Vec3::from_array(d.render.background);
    let film = fresh(&scene);
    film.pixels.iter().filter(|p| p.mean() == Some(background)).count() as u64
}

#[test]
fn light_move_reuses_hits_but_traces_shadows() {
    let e = edit_and_render(|d| {
        let p = d.lights[0].position.as_mut().expect("point light");
        p[1] += 0.5;
    });
    assert_same_bits(&e.film, &e.reference, "light move");
    let Reuse {
        hits,
        shadow_rays,
        pixels,
    } = e.reused;
    // A moved light changes the value of every pixel whose tree shades a surface; those that
    // see only the background keep theirs.
    let sky = background_pixels();
    assert!(sky > 0 && pixels == sky, "{pixels} kept, {sky} background pixels");
    assert_eq!(e.evaluated.primary, (W * H) as u64 - sky, "the others re-shaded");
    assert!(
        most(hits, closest_hits(&e.evaluated)),
        "the trees do not depend on the lights"
    );
    // The other two lights' shadow rays are reused, the moved one's traced again.
    assert!(
        shadow_rays > 0 && shadow_rays < e.rays.shadow,
        "{shadow_rays} of {}",
        e.rays.shadow
    );
}

#[test]
fn camera_move_reuses_nothing() {
    let e = edit_and_render(|d| d.camera.position[0] += 0.1);
    assert_eq!(e.reused, Reuse::default());
    assert_same_bits(&e.film, &e.reference, "camera move");
}

/// Runs the record pass over the whole image (each tile while `keep_going`); whether it ran
/// to the end.
fn record_all(scene: &Scene, cache: &PrimaryCache, keep_going: &(dyn Fn() -> bool + Sync)) -> bool {
    record_pass(&Tracer::new(scene), &tiles_centre_first(W, H, 32), keep_going, cache)
}

/// A render whose camera moved records nothing (it is the fresh render, and the cache is left
/// for a record pass); with the record pass, the next material edit re-shades from the moved
/// camera's values; without it, or after a stopped one, that edit traces what is missing;
/// every image is the fresh render's bits.
#[test]
fn camera_move_defers_recording_to_the_record_pass() {
    let (base, src) = desc();
    let mut moved = base.clone();
    moved.camera.position[0] += 0.1;
    let mut recoloured = moved.clone();
    material(&mut recoloured, "clay").albedo = [0.1, 0.8, 0.3];
    // `record`: how many rows the record pass may record (None: no record pass).
    let run = |record: Option<usize>, record_camera_moves: bool| {
        let mut builder = SceneBuilder::default();
        let mut cache = PrimaryCache::new();
        cache.record_camera_moves = record_camera_moves;
        let s0 = builder.build(&base, &src).expect("builds");
        cache.prepare(&s0, Skips::default());
        assert!(!cache.recording_deferred(), "a first render records");
        render_cached(&s0, &cache);
        let s1 = builder.build(&moved, &src).expect("builds");
        cache.prepare(&s1, Skips::default());
        assert_eq!(cache.recording_deferred(), !record_camera_moves, "camera moved");
        let (film, _) = render_cached(&s1, &cache);
        assert_same_bits(&film, &fresh(&s1), "camera move");
        assert_eq!(cache.reused(), Reuse::default());
        // The same view again (the viewer's full render after a drag's previews).
        cache.prepare(&s1, Skips::default());
        assert_eq!(cache.recording_deferred(), !record_camera_moves, "the same view again");
        if let Some(rows) = record {
            assert!(cache.resume_recording(), "a deferred render leaves a record pass to do");
            let left = std::sync::atomic::AtomicUsize::new(rows);
            let relaxed = std::sync::atomic::Ordering::Relaxed;
            let keep_going = || left.fetch_update(relaxed, relaxed, |n| n.checked_sub(1)).is_ok();
            assert_eq!(record_all(&s1, &cache, &keep_going), rows == usize::MAX);
            assert!(!cache.recording_deferred());
        }
        let s2 = builder.build(&recoloured, &src).expect("builds");
        cache.prepare(&s2, Skips::default());
        assert!(!cache.recording_deferred(), "the camera did not move");
        let (film, _) = render_cached(&s2, &cache);
        assert_same_bits(&film, &fresh(&s2), "material edit after the camera move");
        cache.reused().pixels
    };
    let pixels = (W * H) as u64;
    let recorded = run(Some(usize::MAX), false);
    assert!(
        recorded > pixels / 2,
        "{recorded} of {pixels} pixels kept after the record pass"
    );
    assert_eq!(run(None, false), 0, "no record pass: nothing to keep");
    // Half the rows of the record pass (its tiles are 32 pixels a side).
    let partly = run(Some((W * H / 32 / 2) as usize), false);
    assert!(
        partly > 0 && partly < recorded,
        "half a record pass: {partly} of {recorded}"
    );
    assert_eq!(run(None, true), recorded, "recording during the camera move");
}

/// The viewer's path: two jobs through the worker (the base scene, then `edit`), with
/// re-shading on or off: the second job's streamed image, the fresh render's, and the passes
/// it ran.
fn worker_image(reshade: bool, edit: impl Fn(&mut SceneDesc)) -> (Vec<Vec3>, Vec<Vec3>, Vec<Pass>) {
    let (base, src) = desc();
    let mut builder = SceneBuilder::default();
    let s0 = Arc::new(builder.build(&base, &src).expect("builds"));
    let mut edited = base.clone();
    edit(&mut edited);
    let s1 = Arc::new(builder.build(&edited, &src).expect("builds"));
    let mut w = RenderWorker::spawn(Arc::new(|| {}));
    let opts = RenderOptions {
        reshade,
        ..RenderOptions::default()
    };
    w.submit(s0, opts, JobScope::Full);
    collect_until(&mut w, converged);
    let g = w.submit(s1.clone(), opts, JobScope::Full);
    let mut image = vec![Vec3::splat(-1.0); (W * H) as usize];
    let mut passes = Vec::new();
    for e in collect_until(&mut w, converged) {
        match &e {
            WorkerEvent::Tile { generation, .. } => assert_eq!(*generation, g),
            WorkerEvent::Status(s) => passes.push(s.pass),
            _ => {}
        }
        paint_tile(&mut image, W, &e);
    }
    (image, fresh(&s1).linear_image(), passes)
}

#[test]
fn worker_reshades_to_the_fresh_render_and_can_be_switched_off() {
    let edit = |d: &mut SceneDesc| {
        material(d, "clay").albedo = [0.1, 0.8, 0.3];
        d.lights[0].intensity = 75.0;
    };
    let (on, reference, _) = worker_image(true, edit);
    assert_eq!(on, reference, "re-shading on");
    let (off, reference, _) = worker_image(false, edit);
    assert_eq!(off, reference, "re-shading off");
}

/// After an edit whose values the cache keeps, the worker goes from the first preview
/// straight to full resolution (`schedule::finer_previews_pay`), with the same image; an edit
/// that keeps nothing, or re-shading off, runs every preview.
#[test]
fn worker_skips_the_finer_previews_only_when_values_are_kept() {
    let all: Vec<Pass> = schedule(2, true);
    let first_then_samples: Vec<Pass> = all
        .iter()
        .copied()
        .filter(|p| *p == all[0] || matches!(p, Pass::Samples { .. }))
        .collect();
    let colour = |d: &mut SceneDesc| d.lights[1].color = [1.0, 0.5, 0.5];
    let (image, reference, passes) = worker_image(true, colour);
    assert_eq!(image, reference, "light colour");
    assert_eq!(passes, first_then_samples, "light colour: every value kept");
    let (image, reference, passes) = worker_image(false, colour);
    assert_eq!(image, reference, "light colour, re-shading off");
    assert_eq!(passes, all, "light colour, re-shading off");
    let camera = |d: &mut SceneDesc| d.camera.position[0] += 0.1;
    let (image, reference, passes) = worker_image(true, camera);
    assert_eq!(image, reference, "camera");
    assert_eq!(passes, all, "camera: nothing kept");
}

/// Through the worker: after a camera move it runs the record pass before going idle, so the
/// next material edit keeps values (it skips the finer previews), with the fresh render's
/// image.
#[test]
fn worker_records_after_a_camera_move_and_the_next_edit_reshades() {
    let (base, src) = desc();
    let mut builder = SceneBuilder::default();
    let mut moved = base.clone();
    moved.camera.position[0] += 0.1;
    let mut recoloured = moved.clone();
    material(&mut recoloured, "clay").albedo = [0.1, 0.8, 0.3];
    let mut w = RenderWorker::spawn(Arc::new(|| {}));
    let idle = |e: &WorkerEvent| matches!(e, WorkerEvent::Idle { .. });
    for d in [&base, &moved] {
        let scene = Arc::new(builder.build(d, &src).expect("builds"));
        let g = w.submit(scene, RenderOptions::default(), JobScope::Full);
        let events = collect_until(&mut w, idle);
        assert!(events.iter().all(|e| e.generation() == g));
        let converged_at = events.iter().position(converged).expect("converged");
        assert_eq!(converged_at + 2, events.len(), "idle right after the converged status");
    }
    let s2 = Arc::new(builder.build(&recoloured, &src).expect("builds"));
    w.submit(s2.clone(), RenderOptions::default(), JobScope::Full);
    let mut image = vec![Vec3::splat(-1.0); (W * H) as usize];
    let mut passes = Vec::new();
    for e in collect_until(&mut w, idle) {
        if let WorkerEvent::Status(s) = &e {
            passes.push(s.pass);
        }
        paint_tile(&mut image, W, &e);
    }
    assert_eq!(image, fresh(&s2).linear_image());
    let all = schedule(s2.settings.spp, true);
    assert_eq!(passes.len(), all.len() - 3, "the finer previews skipped: {passes:?}");
}

#[test]
fn geometry_edit_forgets_the_logs() {
    let (base, src) = desc();
    let mut builder = SceneBuilder::default();
    let mut cache = PrimaryCache::new();
    let s0 = builder.build(&base, &src).expect("builds");
    cache.prepare(&s0, Skips::default());
    render_cached(&s0, &cache);
    let mut d = base.clone();
    d.objects[2].center = Some([-1.3, 0.7, 0.2]);
    let s1 = builder.build(&d, &src).expect("builds");
    assert!(
        !cache.prepare(&s1, Skips::default()),
        "a new geometry snapshot invalidates every log"
    );
    let (film, _) = render_cached(&s1, &cache);
    assert_eq!(cache.reused(), Reuse::default());
    assert_same_bits(&film, &fresh(&s1), "sphere moved");
}

/// The cache's memory is bounded: images above `MAX_CACHED_PIXELS` are rendered without it.
#[test]
fn large_images_are_not_cached() {
    let (d, src) = desc();
    let scene = SceneBuilder::default().build(&d, &src).expect("scene");
    assert!(glint::tracer::reshade::cacheable(&scene));
    assert!(glint::tracer::reshade::cacheable(&scene.with_resolution(1920, 1080)));
    assert!(!glint::tracer::reshade::cacheable(&scene.with_resolution(2560, 1440)));
    // Under the limit in pixels, over it in whole 64-pixel blocks.
    assert!(!glint::tracer::reshade::cacheable(&scene.with_resolution(16279, 129)));
}

/// A cache that was never prepared answers nothing and keeps nothing (no panic).
#[test]
fn an_unprepared_cache_is_ignored() {
    let (d, src) = desc();
    let scene = SceneBuilder::default().build(&d, &src).expect("scene");
    let cache = PrimaryCache::new();
    let tracer = Tracer::new(&scene);
    let film = Film::new(W, H);
    let tile = tiles_centre_first(W, H, 32)[0];
    let pass = glint::tracer::Pass::Samples { target: 1 };
    let r = trace_tile(&tracer, &film, tile, pass, &|| true, Some(&cache)).expect("traced");
    let plain = trace_tile(&tracer, &film, tile, pass, &|| true, None).expect("traced");
    assert!(r.pixels == plain.pixels);
    let mut cache = cache;
    assert!(!cache.resume_recording(), "nothing deferred");
    assert!(record_tile(&tracer, tile, &|| true, &cache).is_some());
    let r = trace_tile(&tracer, &film, tile, pass, &|| true, Some(&cache)).expect("traced");
    assert!(r.pixels == plain.pixels);
    assert_eq!(cache.reused(), Reuse::default());
}

/// The cache describes Whitted trees lit by `[[lights]]` alone: path mode, an environment or
/// an emissive material turn it off, and a worker job that switches to path mode after a
/// cached Whitted one streams the fresh path render.
#[test]
fn path_mode_environments_and_emitters_are_not_cached() {
    use glint::scene_desc::{EnvironmentDesc, Integrator};
    use glint::tracer::reshade::cacheable;
    let (base, src) = desc();
    let build = |f: &dyn Fn(&mut SceneDesc)| {
        let mut d = base.clone();
        f(&mut d);
        SceneBuilder::default().build(&d, &src).expect("builds")
    };
    assert!(cacheable(&build(&|_| {})));
    assert!(!cacheable(&build(&|d| d.render.integrator = Integrator::Path)));
    assert!(!cacheable(&build(
        &|d| d.environment = Some(EnvironmentDesc::constant([0.2; 3]))
    )));
    assert!(!cacheable(&build(&|d| material(d, "clay").emission = Some([1.0; 3]))));
    let (image, reference, _) = worker_image(true, |d| {
        d.render.integrator = Integrator::Path;
        material(d, "clay").albedo = [0.1, 0.8, 0.3];
    });
    assert_eq!(image, reference, "path mode through the worker");
}

/// Culled back faces decide hits as the geometry does: with a single-sided material the
/// cache re-shades an edit to the fresh render, and changing the rule itself forgets the
/// logs (they could hold hits the new rule rejects, or miss ones it adds).
#[test]
fn culled_back_faces_keep_the_logs_until_the_rule_changes() {
    let (mut base, src) = desc();
    material(&mut base, "clay").double_sided = Some(false);
    let e = render_edits(base.clone(), &src, &[&|d| material(d, "clay").albedo = [0.2, 0.5, 0.9]]);
    material_only("single-sided material colour", &e);

    let mut builder = SceneBuilder::default();
    let mut cache = PrimaryCache::new();
    let s0 = builder.build(&base, &src).expect("builds");
    assert!(s0.hit_filter.is_some());
    cache.prepare(&s0, Skips::default());
    render_cached(&s0, &cache);
    material(&mut base, "clay").double_sided = Some(true);
    let s1 = builder.build(&base, &src).expect("builds");
    assert!(Arc::ptr_eq(&s0.geometry, &s1.geometry), "the BVHs are reused");
    assert!(!cache.prepare(&s1, Skips::default()), "a new rule forgets the logs");
    let (film, _) = render_cached(&s1, &cache);
    assert_same_bits(&film, &fresh(&s1), "two-sided again");
}

/// `scene` carrying edit counters, as the viewer's document gives them to the scenes it has
/// built ([`Scene::revisions`]).
fn counted(scene: Scene, counters: &EditRevisions) -> Scene {
    Scene {
        revisions: Some(Arc::new(counters.clone())),
        ..scene
    }
}

/// The base scene, then `edit`'s, through one cache, with or without edit counters (moving
/// material `material`'s or light `light`'s counter at the edit): the edited film and what the
/// cache answered.
fn edit_with_counters(
    counters: bool,
    edit: &dyn Fn(&mut SceneDesc),
    material: Option<usize>,
    light: Option<usize>,
) -> (Film, Reuse, Film) {
    let (base, src) = desc();
    let mut revisions = EditRevisions {
        materials: vec![1; base.materials.len()],
        lights: vec![1; base.lights.len()],
    };
    let stamp = |s: Scene, r: &EditRevisions| if counters { counted(s, r) } else { s };
    let mut builder = SceneBuilder::default();
    let mut cache = PrimaryCache::new();
    let s0 = stamp(builder.build(&base, &src).expect("builds"), &revisions);
    cache.prepare(&s0, Skips::default());
    render_cached(&s0, &cache);
    let mut edited = base.clone();
    edit(&mut edited);
    for (list, i) in [(&mut revisions.materials, material), (&mut revisions.lights, light)] {
        if let Some(i) = i {
            list[i] = 2;
        }
    }
    let s1 = stamp(builder.build(&edited, &src).expect("builds"), &revisions);
    assert!(cache.prepare(&s1, Skips::default()), "same geometry: the logs are kept");
    let (film, _) = render_cached(&s1, &cache);
    (film, cache.reused(), fresh(&s1))
}

/// Where the scenes carry the document's edit counters the cache compares only the materials
/// and lights whose counters moved, and re-shades exactly what it does when it compares them
/// all: the same bits (a fresh render's) and the same answers.
#[test]
fn edit_counters_name_what_the_cache_compares() {
    let (base, _) = desc();
    let clay = base.materials.iter().position(|m| m.name == "clay").expect("clay");
    let recolour: &dyn Fn(&mut SceneDesc) = &|d| material(d, "clay").albedo = [0.2, 0.6, 0.3];
    let shinier: &dyn Fn(&mut SceneDesc) = &|d| material(d, "clay").shininess = 200.0;
    let key_colour: &dyn Fn(&mut SceneDesc) = &|d| d.lights[0].color = [0.3, 0.5, 1.0];
    let sun_turned: &dyn Fn(&mut SceneDesc) = &|d| d.lights[1].direction = Some([-0.2, -1.0, -0.3]);
    for (what, edit, m, l) in [
        ("albedo", recolour, Some(clay), None),
        ("shininess", shinier, Some(clay), None),
        ("light colour", key_colour, None, Some(0)),
        ("light direction", sun_turned, None, Some(1)),
    ] {
        let (compared, compared_reuse, reference) = edit_with_counters(false, edit, m, l);
        let (vouched, vouched_reuse, _) = edit_with_counters(true, edit, m, l);
        assert_same_bits(&compared, &reference, what);
        assert_same_bits(&vouched, &reference, what);
        assert_eq!(
            vouched_reuse, compared_reuse,
            "{what}: the counters change what the cache answers"
        );
        assert!(
            vouched_reuse.pixels + vouched_reuse.hits > 0,
            "{what}: nothing re-shaded"
        );
    }
}

/// A counter that did not move where its material did is a bug in the editor; a debug build
/// (the test profile) catches it instead of re-shading from stale values.
#[test]
#[cfg(debug_assertions)]
#[should_panic(expected = "edit counter did not")]
fn a_material_edited_behind_its_counter_is_caught() {
    edit_with_counters(true, &|d| material(d, "clay").albedo = [0.2, 0.6, 0.3], None, None);
}

/// The counters speak for the description, not for the files it names: a texture rewritten
/// on disk under an unchanged description is read again by the builder, and the cache
/// re-shades the pixels that see it (its material reads another image).
#[test]
fn a_texture_rewritten_under_its_counter_is_re_shaded() {
    let dir = crate::support::scenes::scratch("reshade_rewritten_texture");
    let png = dir.join("ball.png");
    let write = |rgb: [u8; 3], age_s: u64| {
        image::RgbImage::from_pixel(4, 4, image::Rgb(rgb))
            .save(&png)
            .expect("png");
        // The builder reads a texture again when its modification time changes.
        let when = std::time::SystemTime::now() - std::time::Duration::from_secs(age_s);
        std::fs::File::options()
            .write(true)
            .open(&png)
            .and_then(|f| f.set_modified(when))
            .expect("set mtime");
    };
    let (mut base, src) = desc();
    // The mirror ball: spheres have texture coordinates, and its diffuse part shows them.
    material(&mut base, "mirror").albedo_texture = Some(png.to_string_lossy().into_owned());
    let revisions = EditRevisions {
        materials: vec![1; base.materials.len()],
        lights: vec![1; base.lights.len()],
    };
    let mut builder = SceneBuilder::default();
    let mut cache = PrimaryCache::new();
    write([250, 20, 20], 100);
    let s0 = counted(builder.build(&base, &src).expect("builds"), &revisions);
    cache.prepare(&s0, Skips::default());
    let (before, _) = render_cached(&s0, &cache);
    write([20, 20, 250], 0);
    let s1 = counted(builder.build(&base, &src).expect("builds"), &revisions);
    assert!(cache.prepare(&s1, Skips::default()), "same geometry: the logs are kept");
    let (after, _) = render_cached(&s1, &cache);
    assert_same_bits(&after, &fresh(&s1), "rewritten texture");
    assert!(before.pixels != after.pixels, "the new texture shows");
    assert!(cache.reused().pixels > 0, "the pixels that never see the ball are kept");
}
