//! Every shortcut the tracer takes is switchable, and switching it off must not change the
//! image (bit for bit), or only within the stated tolerance where the skip is approximate.
//! `cargo bench --bench skips` prints the time each one saves.

use glam::Vec3;
use glint::scene::{Scene, SceneBuilder, SceneSource};
use glint::scene_desc::{SceneDesc, Shading};
use glint::tracer::integrator::Skips;
use glint::tracer::render::{RenderOptions, render_image};
use std::path::Path;

fn default_desc(w: u32, h: u32, spp: u32) -> (SceneDesc, SceneSource) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.toml");
    let (mut d, s) = SceneSource::read(&path).expect("default scene");
    d.render.width = w;
    d.render.height = h;
    d.render.spp = spp;
    (d, s)
}

fn build(d: &SceneDesc, s: &SceneSource, disable_sphere_linear: bool) -> Scene {
    let mut b = SceneBuilder::default();
    b.disable_sphere_linear = disable_sphere_linear;
    b.build(d, s).expect("builds")
}

fn render(scene: &Scene, skips: Skips) -> (Vec<Vec3>, u64) {
    let out = render_image(
        scene,
        &RenderOptions {
            threads: 2,
            skips,
            ..RenderOptions::default()
        },
        &|_| {},
    );
    (out.film.linear_image(), out.counters.total_rays())
}

fn max_abs_diff(a: &[Vec3], b: &[Vec3]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (*x - *y).abs().max_element())
        .fold(0.0, f32::max)
}

#[test]
fn exact_skips_do_not_change_the_image() {
    let (d, s) = default_desc(96, 72, 2);
    let scene = build(&d, &s, false);
    let (base, base_rays) = render(&scene, Skips::default());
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
    ] {
        let (img, rays) = render(&scene, skips);
        assert!(
            img == base,
            "{name}: image changed (max diff {})",
            max_abs_diff(&img, &base)
        );
        assert!(rays > base_rays, "{name}: switching the skip off must trace more rays");
    }
}

#[test]
fn contribution_cutoff_is_within_tolerance() {
    // Approximate: a cut branch carries throughput < min_contribution (1e-4), so it can
    // change a pixel by at most that times the radiance it would have brought back.
    let (d, s) = default_desc(96, 72, 2);
    let scene = build(&d, &s, false);
    let (base, _) = render(&scene, Skips::default());
    let (img, _) = render(
        &scene,
        Skips {
            contribution_cutoff: false,
            ..Skips::default()
        },
    );
    let diff = max_abs_diff(&img, &base);
    assert!(diff < 2e-3, "max diff {diff}");
}

#[test]
fn spheres_without_a_bvh_give_the_same_image() {
    let (d, s) = default_desc(96, 72, 2);
    let linear = build(&d, &s, false);
    let bvh = build(&d, &s, true);
    assert!(linear.geometry.spheres_linear && !bvh.geometry.spheres_linear);
    assert!(render(&linear, Skips::default()).0 == render(&bvh, Skips::default()).0);
}

#[test]
fn flat_planar_mesh_skips_interpolation_within_rounding() {
    // The floor is planar: its interpolated normals equal the face normal up to rounding,
    // so flat shading (no interpolation) must give the smooth image to within float noise.
    let (mut d, s) = default_desc(96, 72, 1);
    let floor = d
        .objects
        .iter_mut()
        .find(|o| o.name.as_deref() == Some("floor"))
        .expect("floor");
    floor.shading = Some(Shading::Flat);
    let flat = render(&build(&d, &s, false), Skips::default()).0;
    let floor = d
        .objects
        .iter_mut()
        .find(|o| o.name.as_deref() == Some("floor"))
        .expect("floor");
    floor.shading = Some(Shading::Smooth);
    let smooth = render(&build(&d, &s, false), Skips::default()).0;
    let diff = max_abs_diff(&flat, &smooth);
    assert!(diff < 1e-4, "max diff {diff}");
}

#[test]
fn adaptive_sampling_off_is_uniform_and_on_stays_close() {
    let (mut d, s) = default_desc(64, 48, 32);
    let uniform = render_image(&build(&d, &s, false), &RenderOptions::default(), &|_| {});
    d.render.adaptive_threshold = 0.02;
    d.render.adaptive_min_spp = 4;
    let adaptive = render_image(&build(&d, &s, false), &RenderOptions::default(), &|_| {});
    let (u_min, u_total) = uniform.film.sample_counts();
    let (_, a_total) = adaptive.film.sample_counts();
    assert_eq!(u_min, 32);
    assert!(a_total < u_total, "adaptive must stop some pixels early");
    // Stopped pixels had a relative standard error below 2%; the image stays within a few
    // percent of display range of the uniform one.
    let (a, u) = (adaptive.film.linear_image(), uniform.film.linear_image());
    let rmse = (a
        .iter()
        .zip(&u)
        .map(|(x, y)| (*x - *y).length_squared() as f64)
        .sum::<f64>()
        / (3 * a.len()) as f64)
        .sqrt();
    assert!(rmse < 0.02, "rmse {rmse}");
}
