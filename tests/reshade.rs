//! Re-shading from cached hits (`tracer::reshade`): after an edit the image must be
//! bit-identical to a fresh render of the edited scene, the cache must actually answer the
//! rays that did not change (all of them after a shading-only edit, all but the moved light's
//! shadow rays after a light move, none after a camera move), and switching it off
//! (`RenderOptions::reshade = false`) must give the same image.

#[path = "common/worker_events.rs"]
mod worker_events;
use worker_events::{collect_until, converged, paint_tile};

use glam::Vec3;
use glint::scene::{Scene, SceneBuilder, SceneSource};
use glint::scene_desc::{SceneDesc, parse_scene_str};
use glint::tracer::film::Film;
use glint::tracer::integrator::Tracer;
use glint::tracer::render::{RenderOptions, apply_tile, render_image, tiles_centre_first, trace_tile_cached};
use glint::tracer::reshade::PrimaryCache;
use glint::tracer::schedule::schedule;
use glint::tracer::stats::RayCounters;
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

/// The worker's progressive schedule through the cache, as `RenderWorker` runs it.
fn render_cached(scene: &Scene, cache: &PrimaryCache) -> Film {
    let tracer = Tracer::new(scene);
    let mut film = Film::new(W, H);
    let (tiles, coarse) = (tiles_centre_first(W, H, 32), tiles_centre_first(W, H, 128));
    for pass in schedule(scene.settings.spp, true) {
        let tiles = if matches!(pass, glint::tracer::Pass::Coarse { .. }) {
            &coarse
        } else {
            &tiles
        };
        let results: Vec<_> = tiles
            .iter()
            .map(|&t| trace_tile_cached(&tracer, &film, t, pass, &|| true, Some(cache)).expect("not cancelled"))
            .collect();
        for r in &results {
            apply_tile(&mut film, r);
        }
    }
    film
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
    /// Closest hits and shadow results answered from the cache.
    reused: (u64, u64),
    /// Sample 0's rays in the edited scene.
    rays: RayCounters,
}

/// Renders the base scene, then the edited one through the same cache.
fn edit_and_render(edit: impl FnOnce(&mut SceneDesc)) -> Edited {
    let (base, src) = desc();
    let mut builder = SceneBuilder::default();
    let mut cache = PrimaryCache::new();
    let s0 = builder.build(&base, &src).expect("builds");
    assert!(!cache.prepare(&s0), "nothing to keep at first");
    render_cached(&s0, &cache);
    assert_eq!(cache.reused(), (0, 0));
    let mut edited = base.clone();
    edit(&mut edited);
    let s1 = builder.build(&edited, &src).expect("builds");
    assert!(cache.prepare(&s1), "same geometry: the logs are kept");
    let film = render_cached(&s1, &cache);
    Edited {
        film,
        reference: fresh(&s1),
        reused: cache.reused(),
        rays: sample0_rays(&s1),
    }
}

/// At least 97% of `total`, and no more than it.
fn most(reused: u64, total: u64) -> bool {
    reused <= total && reused as f64 >= 0.97 * total as f64
}

fn closest_hits(r: &RayCounters) -> u64 {
    r.primary + r.reflection + r.refraction
}

fn assert_same_bits(a: &Film, b: &Film, what: &str) {
    let differing = a.pixels.iter().zip(&b.pixels).filter(|(x, y)| x != y).count();
    assert_eq!(differing, 0, "{what}: {differing} pixels differ from a fresh render");
}

fn shading_only(what: &str, edit: impl FnOnce(&mut SceneDesc)) {
    let e = edit_and_render(edit);
    assert_same_bits(&e.film, &e.reference, what);
    // The rays of every pixel's sample 0 were answered from the cache: only shading ran
    // (but for the deepest glass trees, whose rays past `MAX_LOGGED_RAYS` are not logged).
    let (hits, shadows) = e.reused;
    assert!(hits >= (W * H) as u64, "{what}: every primary hit reused");
    assert!(
        most(hits, closest_hits(&e.rays)),
        "{what}: {hits} closest hits reused of {:?}",
        e.rays
    );
    assert!(
        most(shadows, e.rays.shadow),
        "{what}: {shadows} shadow rays reused of {:?}",
        e.rays
    );
    assert!(e.rays.reflection > 0 && e.rays.refraction > 0 && e.rays.shadow > 0);
}

#[test]
fn material_colour_edit_is_the_fresh_render() {
    shading_only("material colour", |d| material(d, "clay").albedo = [0.2, 0.5, 0.9]);
}

#[test]
fn light_colour_edit_is_the_fresh_render() {
    shading_only("light colour", |d| d.lights[0].color = [0.3, 1.0, 0.4]);
}

#[test]
fn light_intensity_edit_is_the_fresh_render() {
    shading_only("light intensity", |d| {
        d.lights[1].intensity = 1.7;
        d.lights[2].intensity = 5.0;
    });
}

#[test]
fn mirror_and_weight_edits_retrace_their_branches() {
    shading_only("mirror colour", |d| material(d, "mirror").albedo = [0.9, 0.5, 0.2]);
    // Weights change the trees: the floor's mirror branch goes, the mirror's local term
    // grows. Rays are answered only up to where a tree differs from its log.
    let e = edit_and_render(|d| {
        material(d, "mirror").reflectivity = 0.5;
        material(d, "floor").reflectivity = 0.0;
    });
    assert_same_bits(&e.film, &e.reference, "mirror and floor reflectivity");
    let (hits, _) = e.reused;
    assert!(
        hits >= (W * H) as u64 && hits <= closest_hits(&e.rays),
        "{hits} of {:?}",
        e.rays
    );
    // The glass turns partly opaque: its local shading now needs shadow rays it never
    // traced, and its tree changes from there.
    let e = edit_and_render(|d| {
        let g = material(d, "glass");
        g.transparency = 0.3;
        g.albedo = [0.6, 0.6, 0.2];
    });
    assert_same_bits(&e.film, &e.reference, "glass made partly opaque");
    let (hits, shadows) = e.reused;
    assert!(
        hits >= (W * H) as u64 && hits < closest_hits(&e.rays),
        "{hits} of {:?}",
        e.rays
    );
    assert!(shadows < e.rays.shadow);
}

#[test]
fn light_move_reuses_hits_but_traces_shadows() {
    let e = edit_and_render(|d| {
        let p = d.lights[0].position.as_mut().expect("point light");
        p[1] += 0.5;
    });
    assert_same_bits(&e.film, &e.reference, "light move");
    let (hits, shadows) = e.reused;
    assert!(
        most(hits, closest_hits(&e.rays)),
        "the trees do not depend on the lights"
    );
    // The other two lights' shadow rays are reused, the moved one's traced again.
    assert!(shadows > 0 && shadows < e.rays.shadow, "{shadows} of {}", e.rays.shadow);
}

#[test]
fn camera_move_reuses_nothing() {
    let e = edit_and_render(|d| d.camera.position[0] += 0.1);
    assert_eq!(e.reused, (0, 0));
    assert_same_bits(&e.film, &e.reference, "camera move");
}

/// The viewer's path: two jobs through the worker, with re-shading on and off.
fn worker_image(reshade: bool) -> (Vec<Vec3>, Vec<Vec3>) {
    let (base, src) = desc();
    let mut builder = SceneBuilder::default();
    let s0 = Arc::new(builder.build(&base, &src).expect("builds"));
    let mut edited = base.clone();
    material(&mut edited, "clay").albedo = [0.1, 0.8, 0.3];
    edited.lights[0].intensity = 75.0;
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
    for e in collect_until(&mut w, converged) {
        if let WorkerEvent::Tile { generation, .. } = e {
            assert_eq!(generation, g);
        }
        paint_tile(&mut image, W, &e);
    }
    (image, fresh(&s1).linear_image())
}

#[test]
fn worker_reshades_to_the_fresh_render_and_can_be_switched_off() {
    let (on, reference) = worker_image(true);
    assert_eq!(on, reference, "re-shading on");
    let (off, reference) = worker_image(false);
    assert_eq!(off, reference, "re-shading off");
}

#[test]
fn geometry_edit_forgets_the_logs() {
    let (base, src) = desc();
    let mut builder = SceneBuilder::default();
    let mut cache = PrimaryCache::new();
    let s0 = builder.build(&base, &src).expect("builds");
    cache.prepare(&s0);
    render_cached(&s0, &cache);
    let mut d = base.clone();
    d.objects[2].center = Some([-1.3, 0.7, 0.2]);
    let s1 = builder.build(&d, &src).expect("builds");
    assert!(!cache.prepare(&s1), "a new geometry snapshot invalidates every log");
    let film = render_cached(&s1, &cache);
    assert_eq!(cache.reused(), (0, 0));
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
}
