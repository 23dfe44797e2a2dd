//! LDR-FLIP (Andersson et al. 2020, "FLIP: A Difference Evaluator for Alternating Images"): the
//! per-pixel perceived difference, in [0, 1], between two images flipped back and forth on a
//! display seen at a given number of pixels per degree, and its mean. It follows NVIDIA's
//! reference implementation (`FLIP.h` of the `flip-evaluator` package, version 1.7) operation
//! for operation in f32, so the two agree to float rounding (`tests/tracer/flip.rs`). HDR-FLIP (its
//! exposure sweep and tone mapping) and the colour-mapped error image are not here.

use super::{CompareError, Image, check, same_size};
use glam::Vec3;
use std::f32::consts::PI;

/// Pixels per degree of visual angle of a display `display_width_m` metres and
/// `display_width_px` pixels wide, seen from `distance_m` metres (the reference's
/// `calculatePPD`, small-angle form).
pub const fn pixels_per_degree(distance_m: f32, display_width_px: f32, display_width_m: f32) -> f32 {
    distance_m * (display_width_px / display_width_m) * (PI / 180.0)
}

/// FLIP's standard viewing conditions: a 3840-pixel display 0.7 m wide seen from 0.7 m, about
/// 67.02 pixels per degree.
pub const DEFAULT_PIXELS_PER_DEGREE: f32 = pixels_per_degree(0.7, 3840.0, 0.7);

/// The largest pixels per degree [`ldr_flip`] accepts. The filters grow with it (about 0.27
/// and 0.25 pixels of radius per pixel per degree); 1000 is a 4K display seen from over 10 m.
pub const MAX_PIXELS_PER_DEGREE: f32 = 1000.0;

/// The paper's constants (section 4): the colour difference's exponent q_c, the share p_c of
/// the largest difference that is mapped to p_t, the edge detector's width w in degrees, and
/// the feature difference's exponent q_f.
const QC: f32 = 0.7;
const PC: f32 = 0.4;
const PT: f32 = 0.95;
const GW: f32 = 0.082;
const QF: f32 = 0.5;

/// The LDR-FLIP error of an image against a reference.
#[derive(Clone, Debug, PartialEq)]
pub struct FlipMap {
    pub width: u32,
    pub height: u32,
    /// Per pixel, row-major from the top left: 0 where the images look the same, 1 for the
    /// largest perceivable difference.
    pub errors: Vec<f32>,
    /// The mean of `errors` (summed in f64).
    pub mean: f64,
}

/// The LDR-FLIP map of `test` against `reference`, both linear RGB, `width x height`. Each
/// channel is first clamped to [0, 1], as the reference clamps LDR input after decoding it
/// from sRGB to linear; the map is symmetric in the two images. `pixels_per_degree` is the
/// viewing condition ([`DEFAULT_PIXELS_PER_DEGREE`] for the standard one), finite, above 0 and
/// at most [`MAX_PIXELS_PER_DEGREE`].
pub fn ldr_flip(
    width: u32,
    height: u32,
    test: &[Vec3],
    reference: &[Vec3],
    pixels_per_degree: f32,
) -> Result<FlipMap, CompareError> {
    check(width, height, test, reference)?;
    let ppd = pixels_per_degree;
    if !(ppd > 0.0 && ppd <= MAX_PIXELS_PER_DEGREE) {
        return Err(CompareError::PixelsPerDegree(ppd));
    }
    let (w, h) = (width as usize, height as usize);
    let opponent = |p: &[Vec3]| -> Vec<Vec3> {
        p.iter()
            .map(|c| xyz_to_ycxcz(linear_rgb_to_xyz(c.clamp(Vec3::ZERO, Vec3::ONE))))
            .collect()
    };
    let (r, t) = (opponent(reference), opponent(test));
    let color = color_difference(w, h, &r, &t, ppd);
    let feature = feature_difference(w, h, &r, &t, ppd);
    let errors: Vec<f32> = color.iter().zip(&feature).map(|(&c, &f)| c.powf(1.0 - f)).collect();
    let mean = errors.iter().map(|&e| f64::from(e)).sum::<f64>() / errors.len() as f64;
    Ok(FlipMap {
        width,
        height,
        errors,
        mean,
    })
}

/// [`ldr_flip`] of two loaded images (an 8-bit one is already in [0, 1]).
pub fn flip_to_reference(image: &Image, reference: &Image, pixels_per_degree: f32) -> Result<FlipMap, CompareError> {
    same_size(image, reference)?;
    ldr_flip(
        image.width,
        image.height,
        &image.pixels,
        &reference.pixels,
        pixels_per_degree,
    )
}

// Colour spaces, with the reference's D65 white and its matrices (sRGB primaries).

// The reference's literals, kept digit for digit.
#[allow(clippy::excessive_precision)]
const WHITE: Vec3 = Vec3::new(0.950428545, 1.0, 1.088900371);
#[allow(clippy::excessive_precision)]
const INV_WHITE: Vec3 = Vec3::new(1.052156925, 1.0, 0.918357670);

const RGB_TO_XYZ: [[f32; 3]; 3] = [
    [10135552.0 / 24577794.0, 8788810.0 / 24577794.0, 4435075.0 / 24577794.0],
    [2613072.0 / 12288897.0, 8788810.0 / 12288897.0, 887015.0 / 12288897.0],
    [1425312.0 / 73733382.0, 8788810.0 / 73733382.0, 70074185.0 / 73733382.0],
];

#[allow(clippy::excessive_precision)]
const XYZ_TO_RGB: [[f32; 3]; 3] = [
    [3.241003275, -1.537398934, -0.498615861],
    [-0.969224334, 1.875930071, 0.041554224],
    [0.055639423, -0.204011202, 1.057148933],
];

fn mul(m: &[[f32; 3]; 3], c: Vec3) -> Vec3 {
    let row = |r: &[f32; 3]| r[0] * c.x + r[1] * c.y + r[2] * c.z;
    Vec3::new(row(&m[0]), row(&m[1]), row(&m[2]))
}

fn linear_rgb_to_xyz(c: Vec3) -> Vec3 {
    mul(&RGB_TO_XYZ, c)
}

fn xyz_to_linear_rgb(c: Vec3) -> Vec3 {
    mul(&XYZ_TO_RGB, c)
}

/// YCxCz (Zhang and Wandell's S-CIELAB opponent space): CIELAB without the cube root, so that
/// filtering in it is linear in the stimulus.
fn xyz_to_ycxcz(xyz: Vec3) -> Vec3 {
    let v = xyz * INV_WHITE;
    Vec3::new(116.0 * v.y - 16.0, 500.0 * (v.x - v.y), 200.0 * (v.y - v.z))
}

fn ycxcz_to_xyz(c: Vec3) -> Vec3 {
    let y = (c.x + 16.0) / 116.0;
    Vec3::new(y + c.y / 500.0, y, y - c.z / 200.0) * WHITE
}

fn xyz_to_lab(xyz: Vec3) -> Vec3 {
    const DELTA: f32 = 6.0 / 29.0;
    const DELTA_CUBE: f32 = DELTA * (DELTA * DELTA);
    const FACTOR: f32 = 1.0 / (3.0 * (DELTA * DELTA));
    const TERM: f32 = 4.0 / 29.0;
    let f = |v: f32| {
        if v > DELTA_CUBE {
            v.powf(1.0 / 3.0)
        } else {
            FACTOR * v + TERM
        }
    };
    let v = xyz * INV_WHITE;
    let (x, y, z) = (f(v.x), f(v.y), f(v.z));
    Vec3::new(116.0 * y - 16.0, 500.0 * (x - y), 200.0 * (y - z))
}

/// The Hunt effect: colourfulness grows with luminance, so the chroma is scaled by L*/100.
fn hunt(lab: Vec3) -> Vec3 {
    Vec3::new(lab.x, 0.01 * lab.x * lab.y, 0.01 * lab.x * lab.z)
}

/// HyAB (Abasi et al. 2020): city-block in lightness plus Euclidean in a*b*, which fits large
/// colour differences better than Euclidean CIELAB distance.
fn hyab(a: Vec3, b: Vec3) -> f32 {
    let (dl, da, db) = (a.x - b.x, a.y - b.y, a.z - b.z);
    dl.abs() + (da * da + db * db).sqrt()
}

// Separable filtering.

/// `src` convolved along rows (`vertical` false) or columns with the 1-D `taps`, one weight
/// per component, the edge pixels repeated beyond the border as in the reference.
fn convolve<const N: usize>(src: &[[f32; N]], w: usize, h: usize, taps: &[[f32; N]], vertical: bool) -> Vec<[f32; N]> {
    let radius = taps.len() / 2;
    let (len, stride) = if vertical { (h, w) } else { (w, 1) };
    let mut out = vec![[0.0; N]; src.len()];
    for (i, o) in out.iter_mut().enumerate() {
        let pos = if vertical { i / w } else { i % w };
        let start = i - pos * stride;
        for (k, tap) in taps.iter().enumerate() {
            let j = (pos + k).saturating_sub(radius).min(len - 1);
            let s = &src[start + j * stride];
            for c in 0..N {
                o[c] += tap[c] * s[c];
            }
        }
    }
    out
}

/// The reference's 1-D Gaussian of the paper's form `a sqrt(pi / b) exp(-pi^2 x^2 / b)`, `x2`
/// the squared distance in degrees.
fn gaussian(x2: f32, a: f32, b: f32) -> f32 {
    a * (PI / b).sqrt() * (-(PI * PI) * x2 / b).exp()
}

/// The square root of [`gaussian`]'s amplitude: a 2-D Gaussian whose amplitude is shared
/// between its two 1-D passes.
fn gaussian_sqrt(x2: f32, a: f32, b: f32) -> f32 {
    (a * (PI / b).sqrt()).sqrt() * (-(PI * PI) * x2 / b).exp()
}

/// The contrast sensitivity functions' parameters (paper, table 1): the achromatic and
/// red-green channels are one Gaussian each, the blue-yellow channel the sum of two.
const A1: [f32; 3] = [1.0, 1.0, 34.1];
const B1: [f32; 3] = [0.0047, 0.0053, 0.04];
const A2_BLUE_YELLOW: f32 = 13.5;
const B2_BLUE_YELLOW: f32 = 0.025;

/// The spatial filters' radius in pixels: three standard deviations of the widest Gaussian
/// (the largest b among all six, as the reference takes it, the second Gaussians of the
/// achromatic and red-green channels being 1e-5).
fn spatial_filter_radius(ppd: f32) -> usize {
    let b_max = B1[0].max(B1[1]).max(B1[2]).max(B2_BLUE_YELLOW).max(1.0e-5);
    (3.0 * (b_max / (2.0 * (PI * PI))).sqrt() * ppd).ceil() as usize
}

/// The 1-D taps of the contrast sensitivity filters: per tap (Y, Cx, first blue-yellow
/// Gaussian, second one). Y and Cx sum to 1; the blue-yellow pair is scaled together so that
/// its two 2-D sums add up to 1 (the reference's separation of a sum of Gaussians).
fn spatial_taps(ppd: f32) -> Vec<[f32; 4]> {
    let radius = spatial_filter_radius(ppd);
    let dx = 1.0 / ppd;
    let mut taps: Vec<[f32; 4]> = (0..2 * radius + 1)
        .map(|i| {
            let x = (i as f32 - radius as f32) * dx;
            let x2 = x * x;
            [
                gaussian(x2, A1[0], B1[0]),
                gaussian(x2, A1[1], B1[1]),
                gaussian_sqrt(x2, A1[2], B1[2]),
                gaussian_sqrt(x2, A2_BLUE_YELLOW, B2_BLUE_YELLOW),
            ]
        })
        .collect();
    let mut sum = [0.0f32; 4];
    for t in &taps {
        for c in 0..4 {
            sum[c] += t[c];
        }
    }
    let norm = [
        1.0 / sum[0],
        1.0 / sum[1],
        1.0 / (sum[2] * sum[2] + sum[3] * sum[3]).sqrt(),
    ];
    for t in &mut taps {
        *t = [t[0] * norm[0], t[1] * norm[1], t[2] * norm[2], t[3] * norm[2]];
    }
    taps
}

/// The colour pipeline (paper, section 4.1): both images filtered by the contrast sensitivity
/// functions in YCxCz, brought back to linear RGB and clamped, compared with HyAB in
/// Hunt-adjusted CIELAB, and the difference compressed to [0, 1]: `d^q_c`, the range up to
/// `p_c c_max` mapped linearly to [0, p_t] and the rest to (p_t, 1].
fn color_difference(w: usize, h: usize, r: &[Vec3], t: &[Vec3], ppd: f32) -> Vec<f32> {
    let taps = spatial_taps(ppd);
    let filtered = |img: &[Vec3]| -> Vec<Vec3> {
        let split: Vec<[f32; 4]> = img.iter().map(|c| [c.x, c.y, c.z, c.z]).collect();
        let rows = convolve(&split, w, h, &taps, false);
        convolve(&rows, w, h, &taps, true)
            .into_iter()
            .map(|s| {
                let rgb = xyz_to_linear_rgb(ycxcz_to_xyz(Vec3::new(s[0], s[1], s[2] + s[3])));
                hunt(xyz_to_lab(linear_rgb_to_xyz(rgb.clamp(Vec3::ZERO, Vec3::ONE))))
            })
            .collect()
    };
    // The largest difference: between Hunt-adjusted green and blue.
    let lab = |c: Vec3| hunt(xyz_to_lab(linear_rgb_to_xyz(c)));
    let cmax = hyab(lab(Vec3::Y), lab(Vec3::Z)).powf(QC);
    let pccmax = PC * cmax;
    filtered(r)
        .into_iter()
        .zip(filtered(t))
        .map(|(a, b)| {
            let d = hyab(a, b).powf(QC);
            if d < pccmax {
                d * (PT / pccmax)
            } else {
                PT + ((d - pccmax) / (cmax - pccmax)) * (1.0 - PT)
            }
        })
        .collect()
}

/// The 1-D taps of the feature detectors, per tap (Gaussian, first derivative, second
/// derivative), standard deviation `w / 2` degrees: the Gaussian sums to 1, each derivative's
/// positive taps to 1 and its negative ones to -1.
fn feature_taps(ppd: f32) -> Vec<[f32; 3]> {
    let sd = 0.5 * GW * ppd;
    let radius = (3.0 * sd).ceil() as usize;
    let mut taps: Vec<[f32; 3]> = (0..2 * radius + 1)
        .map(|i| {
            let x = i as f32 - radius as f32;
            let g = (-(x * x) / (2.0 * sd * sd)).exp();
            [g, -x * g, (x * x / (sd * sd) - 1.0) * g]
        })
        .collect();
    let (mut g_sum, mut pos, mut neg) = (0.0f32, [0.0f32; 2], [0.0f32; 2]);
    for t in &taps {
        g_sum += t[0];
        for k in 0..2 {
            if t[k + 1] > 0.0 {
                pos[k] += t[k + 1];
            } else {
                neg[k] -= t[k + 1];
            }
        }
    }
    for t in &mut taps {
        let d = |k: usize| t[k + 1] / if t[k + 1] > 0.0 { pos[k] } else { neg[k] };
        *t = [t[0] / g_sum, d(0), d(1)];
    }
    taps
}

/// The feature pipeline (paper, section 4.2): edges (first derivative) and points (second
/// derivative) of the achromatic channel, normalised to [0, 1], and per pixel
/// `(max(|edge_r - edge_t|, |point_r - point_t|) / sqrt 2)^q_f`.
fn feature_difference(w: usize, h: usize, r: &[Vec3], t: &[Vec3], ppd: f32) -> Vec<f32> {
    let taps = feature_taps(ppd);
    // Rows: (first derivative, second derivative, Gaussian); columns: the derivatives
    // smoothed by the Gaussian, and the smoothed rows differentiated.
    let row_taps: Vec<[f32; 3]> = taps.iter().map(|&[g, dg, ddg]| [dg, ddg, g]).collect();
    let column_taps: Vec<[f32; 4]> = taps.iter().map(|&[g, dg, ddg]| [g, g, dg, ddg]).collect();
    let features = |img: &[Vec3]| -> Vec<(f32, f32)> {
        const ONE_OVER_116: f32 = 1.0 / 116.0;
        const SIXTEEN_OVER_116: f32 = 16.0 / 116.0;
        let gray: Vec<[f32; 3]> = img.iter().map(|c| [c.x * ONE_OVER_116 + SIXTEEN_OVER_116; 3]).collect();
        let rows = convolve(&gray, w, h, &row_taps, false);
        let split: Vec<[f32; 4]> = rows.iter().map(|&[dx, ddx, g]| [dx, ddx, g, g]).collect();
        convolve(&split, w, h, &column_taps, true)
            .into_iter()
            .map(|[dx, ddx, dy, ddy]| ((dx * dx + dy * dy).sqrt(), (ddx * ddx + ddy * ddy).sqrt()))
            .collect()
    };
    let norm = 1.0 / 2.0f32.sqrt();
    features(r)
        .into_iter()
        .zip(features(t))
        .map(|((edge_r, point_r), (edge_t, point_t))| {
            let edge = (edge_r - edge_t).abs();
            let point = (point_r - point_t).abs();
            (norm * if edge > point { edge } else { point }).powf(QF)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(w: u32, h: u32) -> Vec<Vec3> {
        (0..w * h)
            .map(|i| Vec3::new((i % w) as f32 / w as f32, (i / w) as f32 / h as f32, 0.25))
            .collect()
    }

    #[test]
    fn standard_viewing_conditions_are_67_pixels_per_degree() {
        // 0.7 m * 3840 px / 0.7 m * pi / 180.
        assert!((DEFAULT_PIXELS_PER_DEGREE - 67.020_65).abs() < 1e-4);
        assert_eq!(spatial_filter_radius(DEFAULT_PIXELS_PER_DEGREE), 10);
        // sd = 0.041 * 67.02 = 2.748 pixels; 3 sd rounded up.
        assert_eq!(feature_taps(DEFAULT_PIXELS_PER_DEGREE).len(), 2 * 9 + 1);
    }

    #[test]
    fn filters_are_normalised() {
        let taps = spatial_taps(DEFAULT_PIXELS_PER_DEGREE);
        let sum = |c: usize| taps.iter().map(|t| t[c]).sum::<f32>();
        assert!((sum(0) - 1.0).abs() < 1e-6 && (sum(1) - 1.0).abs() < 1e-6);
        // The two blue-yellow Gaussians, each applied in both passes: squared sums add to 1.
        assert!((sum(2) * sum(2) + sum(3) * sum(3) - 1.0).abs() < 1e-6);
        let f = feature_taps(DEFAULT_PIXELS_PER_DEGREE);
        assert!((f.iter().map(|t| t[0]).sum::<f32>() - 1.0).abs() < 1e-6);
        for k in 1..3 {
            let pos: f32 = f.iter().map(|t| t[k].max(0.0)).sum();
            let neg: f32 = f.iter().map(|t| t[k].min(0.0)).sum();
            assert!((pos - 1.0).abs() < 1e-6 && (neg + 1.0).abs() < 1e-6, "{k}: {pos} {neg}");
        }
    }

    #[test]
    fn colour_spaces_round_trip() {
        for c in [Vec3::new(0.2, 0.5, 0.9), Vec3::ONE, Vec3::new(1.0, 0.0, 0.3)] {
            let back = xyz_to_linear_rgb(ycxcz_to_xyz(xyz_to_ycxcz(linear_rgb_to_xyz(c))));
            assert!((back - c).abs().max_element() < 1e-5, "{c} -> {back}");
        }
        // White is L* = 100 with no chroma.
        let white = xyz_to_lab(linear_rgb_to_xyz(Vec3::ONE));
        assert!(
            (white - Vec3::new(100.0, 0.0, 0.0)).abs().max_element() < 1e-3,
            "{white}"
        );
    }

    #[test]
    fn identical_images_are_zero_and_the_map_is_symmetric() {
        let a = ramp(16, 12);
        let m = ldr_flip(16, 12, &a, &a, DEFAULT_PIXELS_PER_DEGREE).expect("ok");
        assert!(m.errors.iter().all(|&e| e == 0.0) && m.mean == 0.0);
        let b: Vec<Vec3> = a.iter().map(|c| *c * 0.5).collect();
        let ab = ldr_flip(16, 12, &a, &b, DEFAULT_PIXELS_PER_DEGREE).expect("ok");
        let ba = ldr_flip(16, 12, &b, &a, DEFAULT_PIXELS_PER_DEGREE).expect("ok");
        assert_eq!(ab, ba);
        assert!(ab.mean > 0.0 && ab.errors.iter().all(|e| (0.0..=1.0).contains(e)));
    }

    #[test]
    fn values_beyond_display_range_are_clamped() {
        let a = ramp(8, 8);
        let over: Vec<Vec3> = a.iter().map(|c| *c * 2.0 - Vec3::splat(0.5)).collect();
        let clamped = crate::compare::clamp_unit(&over);
        let m = ldr_flip(8, 8, &over, &clamped, DEFAULT_PIXELS_PER_DEGREE).expect("ok");
        assert_eq!(m.mean, 0.0);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let a = vec![Vec3::ZERO; 4];
        for ppd in [0.0, -1.0, f32::NAN, f32::INFINITY, 1001.0] {
            let e = ldr_flip(2, 2, &a, &a, ppd).expect_err("bad ppd");
            assert!(matches!(e, CompareError::PixelsPerDegree(_)), "{e}");
        }
        assert_eq!(
            ldr_flip(2, 2, &a, &a[..3], 60.0),
            Err(CompareError::BadBuffer { expected: 4, found: 3 })
        );
        // A filter much wider than the image still works (edges repeat).
        assert!(ldr_flip(1, 1, &a[..1], &[Vec3::ONE], 200.0).expect("ok").mean > 0.9);
    }
}
