//! Determinism. The same bits for 1, 2 and more threads, for any tile size and for
//! any tile order (including the viewer's preview passes); equal-distance hits (coincident
//! quads and coincident spheres with different materials) resolved the same way every time.

use super::common::{Rng, asset_dir, build_scene, record, render_with, repo_assets};
use glam::Vec3;
use glint::math::Ray;
use glint::scene::Scene;
use glint::scene::geometry::TraversalCost;
use glint::tracer::render::{apply_tile, trace_tile};
use glint::tracer::schedule::schedule;
use glint::tracer::tiles::tiles_centre_first;
use glint::tracer::{Film, RenderOptions, Tracer};
use serde_json::json;

fn default_scene() -> Scene {
    let s = Scene::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.toml"))
        .expect("default scene");
    let mut s = s.with_resolution(80, 60);
    s.settings.spp = 4;
    s
}

fn bits(img: &[Vec3]) -> Vec<[u32; 3]> {
    img.iter().map(|p| p.to_array().map(f32::to_bits)).collect()
}

/// Renders through the tile API with the tiles in a shuffled order, previews included.
fn render_shuffled(scene: &Scene, tile: u32, seed: u64) -> Vec<Vec3> {
    let tracer = Tracer::new(scene);
    let mut film = Film::new(scene.settings.width, scene.settings.height);
    let mut tiles = tiles_centre_first(scene.settings.width, scene.settings.height, tile);
    let mut rng = Rng::new(seed);
    for pass in schedule(scene.settings.spp, true) {
        for i in (1..tiles.len()).rev() {
            tiles.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
        }
        for &t in &tiles {
            let r = trace_tile(&tracer, &film, t, pass, &|| true, None).expect("not cancelled");
            apply_tile(&mut film, &r);
        }
    }
    film.linear_image()
}

fn check_scene(name: &str, scene: &Scene, rows: &mut serde_json::Map<String, serde_json::Value>) -> usize {
    let base = bits(
        &render_with(
            scene,
            &RenderOptions {
                threads: 1,
                ..Default::default()
            },
        )
        .0,
    );
    let mut variants = 0;
    let mut differing = 0;
    for threads in [1usize, 2, 3, 8] {
        for tile in [5u32, 16, 32, 64] {
            let img = render_with(
                scene,
                &RenderOptions {
                    threads,
                    tile_size: tile,
                    ..Default::default()
                },
            )
            .0;
            variants += 1;
            differing += (bits(&img) != base) as usize;
        }
    }
    for seed in 0..3 {
        variants += 1;
        differing += (bits(&render_shuffled(scene, 8 + 8 * seed as u32, seed)) != base) as usize;
    }
    rows.insert(name.into(), json!({"variants": variants, "differing": differing}));
    differing
}

fn coincident_scene() -> Scene {
    let floor = repo_assets().join("floor.obj");
    let toml = format!(
        r#"
[camera]
position = [0.0, 2.0, 3.0]
look_at = [0.0, 0.0, 0.0]
[render]
width = 64
height = 48
spp = 2
[[materials]]
name = "red"
albedo = [0.9, 0.1, 0.1]
[[materials]]
name = "green"
albedo = [0.1, 0.9, 0.1]
[[lights]]
kind = "directional"
direction = [0.2, -1.0, -0.3]
intensity = 2.0
[[objects]]
kind = "mesh"
path = "{f}"
material = "red"
scale = 3.0
[[objects]]
kind = "mesh"
path = "{f}"
material = "green"
scale = 3.0
[[objects]]
kind = "sphere"
center = [0.6, 0.5, 0.0]
radius = 0.5
material = "red"
[[objects]]
kind = "sphere"
center = [0.6, 0.5, 0.0]
radius = 0.5
material = "green"
"#,
        f = floor.display()
    );
    build_scene(&toml, &asset_dir())
}

#[test]
fn same_bits_for_any_thread_count_and_tile_order() {
    let mut rows = serde_json::Map::new();
    let d1 = check_scene("default_scene", &default_scene(), &mut rows);
    let coincident = coincident_scene();
    let d2 = check_scene("coincident_surfaces", &coincident, &mut rows);
    // The same ray, asked again and again, gets the same primitive.
    let g = &coincident.geometry;
    let mut rng = Rng::new(5);
    let mut unstable = 0;
    for _ in 0..20_000 {
        let o = Vec3::new(0.0, 2.0, 3.0);
        let d = ((rng.in_ball() * 1.5).as_vec3() - o).normalize();
        let ray = Ray::new(o, d);
        let first = g.intersect(&ray, f32::INFINITY, &mut TraversalCost::default());
        for _ in 0..3 {
            if g.intersect(&ray, f32::INFINITY, &mut TraversalCost::default()) != first {
                unstable += 1;
            }
        }
    }
    record(
        "determinism",
        json!({"scenes": rows, "unstable_equal_distance_hits": unstable}),
    );
    assert_eq!(d1 + d2, 0, "images differ between thread counts / tile orders");
    assert_eq!(unstable, 0);
}
