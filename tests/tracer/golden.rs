//! Golden images of the shipped scenes: 128x96 at 4 spp, compared as sRGB 8-bit.
//! Tolerance: a pixel differs when a channel is off by more than 3/255; at most 0.5% of
//! pixels may differ (room for rounding changes along silhouettes and shadow edges, not for
//! a change of look). On failure the new image and a difference image go to target/golden/;
//! `GLINT_UPDATE_GOLDEN=1 cargo test --test tracer golden::` rewrites the references.

use super::support::root;
use glint::image_io::{encode_png, to_srgb8_bytes};
use glint::scene::Scene;
use glint::tracer::render::{RenderOptions, render_image};

const W: u32 = 128;
const H: u32 = 96;
const CHANNEL_TOLERANCE: u8 = 3;
const MAX_DIFFERING_FRACTION: f64 = 0.005;

fn check(name: &str) {
    let scene = Scene::load(&root().join("scenes").join(format!("{name}.toml"))).expect("shipped scene loads");
    let mut scene = scene.with_resolution(W, H);
    scene.settings.spp = 4;
    let out = render_image(&scene, &RenderOptions::default(), &|_| {});
    let img = out.film.linear_image();
    assert_eq!(out.counters.nonfinite_samples, 0, "{name}: non-finite samples");
    let png = encode_png(&img, W, H, scene.settings.exposure_ev).expect("encode");
    let golden_path = root().join("tests/golden").join(format!("{name}.png"));
    if std::env::var_os("GLINT_UPDATE_GOLDEN").is_some() {
        std::fs::create_dir_all(golden_path.parent().expect("dir")).expect("mkdir");
        std::fs::write(&golden_path, &png).expect("write golden");
        return;
    }
    let reference = image::open(&golden_path)
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e} (run with GLINT_UPDATE_GOLDEN=1 to create it)",
                golden_path.display()
            )
        })
        .to_rgb8();
    assert_eq!(reference.dimensions(), (W, H));
    let got = to_srgb8_bytes(&img, scene.settings.exposure_ev);
    let mut differing = 0usize;
    let mut diff = Vec::with_capacity(got.len());
    for (a, b) in got.chunks(3).zip(reference.as_raw().chunks(3)) {
        let d = a.iter().zip(b).map(|(x, y)| x.abs_diff(*y)).max().unwrap_or(0);
        if d > CHANNEL_TOLERANCE {
            differing += 1;
        }
        diff.extend([d.saturating_mul(16); 3]);
    }
    let fraction = differing as f64 / (W * H) as f64;
    if fraction > MAX_DIFFERING_FRACTION {
        let out_dir = root().join("target/golden");
        std::fs::create_dir_all(&out_dir).expect("mkdir");
        std::fs::write(out_dir.join(format!("{name}.new.png")), &png).expect("write new");
        let diff_png = image::RgbImage::from_raw(W, H, diff).expect("diff image");
        diff_png
            .save(out_dir.join(format!("{name}.diff.png")))
            .expect("write diff");
        panic!(
            "{name}: {differing} pixels ({:.2}%) differ by more than {CHANNEL_TOLERANCE}/255; new and diff images in {}",
            fraction * 100.0,
            out_dir.display()
        );
    }
}

#[test]
fn golden_default() {
    check("default");
}

#[test]
fn golden_cornell() {
    check("cornell");
}

#[test]
fn golden_bunny() {
    check("bunny");
}

#[test]
fn golden_spheres() {
    check("spheres");
}

#[test]
fn golden_textured() {
    check("textured");
}
