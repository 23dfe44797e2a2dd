//! LDR-FLIP against NVIDIA's reference implementation: small image pairs built here exactly as
//! `scripts/flip_expected.py` builds them, and the reference's error maps and means that the
//! script wrote to `tests/data/flip/` (`flip-evaluator` 1.7, inputs sRGB-encoded as for LDR
//! files). Tolerances: the mean within 1e-4 relative, each pixel within 1e-3; the two compute
//! the same f32 operations, so what is left is libm rounding and the sRGB round trip.

use glam::Vec3;
use glint::compare::flip::{DEFAULT_PIXELS_PER_DEGREE, ldr_flip};
use std::path::Path;

const W: u32 = 48;
const H: u32 = 40;

/// The script's integer hash (wrapping u32 arithmetic).
fn hash32(x: u32, y: u32, seed: u32) -> u32 {
    let h = x
        .wrapping_mul(374761393)
        .wrapping_add(y.wrapping_mul(668265263))
        .wrapping_add(seed.wrapping_mul(2246822519));
    let h = (h ^ (h >> 13)).wrapping_mul(1274126177);
    h ^ (h >> 16)
}

/// In [-127.5, 127.5] / 1024: every value is exact in f32, so both sides hold the same pixels.
fn noise(x: u32, y: u32, seed: u32) -> f32 {
    ((hash32(x, y, seed) & 255) as f32 - 127.5) / 1024.0
}

fn gradient(x: u32, y: u32) -> Vec3 {
    Vec3::new(x as f32 / 64.0, y as f32 / 64.0, (x + y) as f32 / 128.0)
}

fn noisy(x: u32, y: u32) -> Vec3 {
    gradient(x, y) + Vec3::new(noise(x, y, 1), noise(x, y, 2), noise(x, y, 3))
}

fn edge_at(k: u32) -> impl Fn(u32, u32) -> Vec3 {
    move |x, _| {
        if x < k {
            Vec3::new(0.0625, 0.0625, 0.25)
        } else {
            Vec3::new(0.875, 0.75, 0.5)
        }
    }
}

fn patch(colour: Vec3) -> impl Fn(u32, u32) -> Vec3 {
    move |x, y| {
        if (16..32).contains(&x) && (12..28).contains(&y) {
            colour
        } else {
            gradient(x, y)
        }
    }
}

fn image(f: impl Fn(u32, u32) -> Vec3) -> Vec<Vec3> {
    (0..H)
        .flat_map(|y| (0..W).map(move |x| (x, y)))
        .map(|(x, y)| f(x, y))
        .collect()
}

/// The script's `means.txt` line for `name`: (pixels per degree, mean), and its map.
fn expected(name: &str) -> (f32, f64, Vec<f32>) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/flip");
    let means = std::fs::read_to_string(dir.join("means.txt")).expect("means.txt");
    let line = means
        .lines()
        .find(|l| l.split_whitespace().next() == Some(name))
        .unwrap_or_else(|| panic!("{name} in means.txt"));
    let fields: Vec<&str> = line.split_whitespace().collect();
    let ppd: f32 = fields[1].parse().expect("ppd");
    let mean: f64 = fields[2].parse().expect("mean");
    let bytes = std::fs::read(dir.join(format!("{name}.f32"))).expect("map");
    let map: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    assert_eq!(map.len(), (W * H) as usize, "{name}.f32");
    (ppd, mean, map)
}

/// Compares with the reference; returns (worst pixel difference, mean difference).
fn agree(name: &str, test: &[Vec3], reference: &[Vec3], ppd: f32) -> (f32, f64) {
    let (want_ppd, want_mean, want) = expected(name);
    assert_eq!(ppd, want_ppd, "{name}: the reference used another viewing condition");
    let got = ldr_flip(W, H, test, reference, ppd).expect("same size");
    let (mut worst, mut at) = (0.0f32, 0);
    for (i, (g, e)) in got.errors.iter().zip(&want).enumerate() {
        if (g - e).abs() > worst {
            (worst, at) = ((g - e).abs(), i);
        }
    }
    let mean_diff = (got.mean - want_mean).abs();
    println!(
        "{name}: mean {:.8} (reference {want_mean:.8}, off by {mean_diff:.2e}), worst pixel off by {worst:.2e}",
        got.mean
    );
    assert!(
        worst <= 1e-3,
        "{name}: pixel ({}, {}) is {} against the reference's {}",
        at % W as usize,
        at / W as usize,
        got.errors[at],
        want[at]
    );
    assert!(
        mean_diff <= 1e-4 * want_mean,
        "{name}: mean {} vs {want_mean}",
        got.mean
    );
    (worst, mean_diff)
}

#[test]
fn the_standard_viewing_condition_is_the_references() {
    let (ppd, _, _) = expected("noise");
    assert_eq!(DEFAULT_PIXELS_PER_DEGREE, ppd);
}

#[test]
fn noise_on_a_gradient() {
    agree("noise", &image(noisy), &image(gradient), DEFAULT_PIXELS_PER_DEGREE);
}

#[test]
fn noise_at_30_pixels_per_degree() {
    agree("noise_ppd30", &image(noisy), &image(gradient), 30.0);
}

#[test]
fn a_shifted_edge() {
    agree(
        "edge",
        &image(edge_at(22)),
        &image(edge_at(20)),
        DEFAULT_PIXELS_PER_DEGREE,
    );
}

#[test]
fn a_colour_change() {
    let test = image(patch(Vec3::new(0.25, 0.375, 0.125)));
    let reference = image(patch(Vec3::new(0.5, 0.25, 0.125)));
    agree("colour", &test, &reference, DEFAULT_PIXELS_PER_DEGREE);
}

#[test]
fn values_beyond_display_range() {
    // Up to 4x display white and below 0: only the clamped values count.
    let test = image(|x, y| 4.0 * noisy(x, y));
    let reference = image(|x, y| 4.0 * gradient(x, y));
    agree("bright", &test, &reference, DEFAULT_PIXELS_PER_DEGREE);
}

#[test]
fn identical_images_are_exactly_zero() {
    let a = image(noisy);
    let (_, mean, map) = expected("identical");
    assert!(mean == 0.0 && map.iter().all(|&e| e == 0.0), "the reference's own zero");
    let m = ldr_flip(W, H, &a, &a, DEFAULT_PIXELS_PER_DEGREE).expect("ok");
    assert!(m.mean == 0.0 && m.errors.iter().all(|&e| e == 0.0));
}
