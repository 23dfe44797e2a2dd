//! The path integrator against Mitsuba 3.9.1's `path` integrator (`llvm_ad_rgb`), on the five
//! scenes of `tests/path_refs/` (written for both renderers by `scripts/mitsuba_path_refs.py`):
//! diffuse inter-reflection under an emissive quad, rough metal and plastic under an emissive
//! sphere and a constant sky, a diffuse mesh under a constant sky only, an equirect map with a
//! sun, and a glass ball's caustic on a floor.
//!
//! Each reference is a 16384-spp Mitsuba render (the caustic 65536). Glint at N spp must score
//! within 1.5x of an independent Mitsuba render at the same N (another seed) against that
//! reference, in relMSE and in mean LDR-FLIP. An integrator that is wrong by more than noise
//! (a missing lobe, a bad MIS weight, a wrong map orientation) scores far above the noise
//! floor that the independent render measures, and fails.

use glam::Vec3;
use glint::compare::{DEFAULT_PIXELS_PER_DEGREE, Image, ldr_flip, metrics};
use glint::scene::Scene;
use glint::tracer::render::{RenderOptions, render_image};
use std::path::{Path, PathBuf};

fn refs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests").join("path_refs")
}

fn load_exr(name: &str) -> Image {
    let path = refs_dir().join(name);
    Image::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Glint's render of `scene` at `spp`, with a seed other than any the Mitsuba renders used.
fn render_glint(scene: &str, spp: u32) -> Vec<Vec3> {
    let path = refs_dir().join(format!("{scene}.toml"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let text = text
        .replace("\nspp = 64\n", &format!("\nspp = {spp}\n"))
        .replace("\nseed = 0\n", "\nseed = 7\n");
    assert!(
        text.contains(&format!("\nspp = {spp}\n")),
        "{scene}: the spp line moved"
    );
    let s = Scene::from_toml_str(&text, &path, &refs_dir()).unwrap_or_else(|e| panic!("{e}"));
    render_image(&s, &RenderOptions::default(), &|_| {}).film.linear_image()
}

struct Scores {
    rel_mse: f64,
    flip: f64,
}

fn scores(image: &[Vec3], reference: &Image) -> Scores {
    let m = metrics(reference.width, reference.height, image, &reference.pixels).expect("same size");
    let flip = ldr_flip(
        reference.width,
        reference.height,
        image,
        &reference.pixels,
        DEFAULT_PIXELS_PER_DEGREE,
    )
    .expect("same size")
    .mean;
    Scores {
        rel_mse: m.rel_mse,
        flip,
    }
}

/// Glint at `spp` against Mitsuba at `spp`, both against the reference; `factor` the
/// allowed ratio.
fn check(scene: &str, spp: u32, factor: f64) {
    let reference = load_exr(&format!("{scene}_ref.exr"));
    let mitsuba = load_exr(&format!("{scene}_mitsuba_{spp}spp.exr"));
    let glint = render_glint(scene, spp);
    let g = scores(&glint, &reference);
    let m = scores(&mitsuba.pixels, &reference);
    let mean = |p: &[Vec3]| p.iter().map(|c| (c.x + c.y + c.z) as f64 / 3.0).sum::<f64>() / p.len() as f64;
    eprintln!(
        "{scene} at {spp} spp: relMSE glint {:.5} mitsuba {:.5} (ratio {:.2}); mean FLIP glint {:.4} \
         mitsuba {:.4} (ratio {:.2}); mean radiance glint {:.4} reference {:.4}",
        g.rel_mse,
        m.rel_mse,
        g.rel_mse / m.rel_mse,
        g.flip,
        m.flip,
        g.flip / m.flip,
        mean(&glint),
        mean(&reference.pixels),
    );
    assert!(
        g.rel_mse <= factor * m.rel_mse,
        "{scene}: relMSE {} is over {factor}x Mitsuba's {}",
        g.rel_mse,
        m.rel_mse
    );
    assert!(
        g.flip <= factor * m.flip,
        "{scene}: mean FLIP {} is over {factor}x Mitsuba's {}",
        g.flip,
        m.flip
    );
}

#[test]
fn diffuse_interreflection_under_an_emissive_quad() {
    check("cornell_emissive", 64, 1.5);
}

#[test]
fn rough_metal_and_plastic_under_an_emissive_sphere_and_a_sky() {
    check("rough_metal_plastic", 64, 1.5);
}

#[test]
fn diffuse_mesh_under_a_constant_sky() {
    check("sky_only_mesh", 64, 1.5);
}

#[test]
fn rotated_environment_map_with_a_sun() {
    check("envmap_sun", 64, 1.5);
}

#[test]
fn glass_caustic_on_a_floor() {
    // The caustic is found only by BSDF paths that reach the lamp through the glass: its error
    // is heavy-tailed at low spp, so it is compared at 256.
    check("glass_caustic", 256, 1.5);
}
