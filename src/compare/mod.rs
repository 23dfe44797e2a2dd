//! Image comparison without a GUI: RMSE, relMSE, PSNR and the largest difference between two
//! linear images of the same size, a difference heat map, and the perceptual LDR-FLIP error
//! ([`flip`]). Used by `glint compare`, `glint render --reference` and the viewer's A/B tools.
//! It does not read or write files beyond [`Image::load`] and [`DiffHeatMap::save_png`].

pub mod flip;

pub use flip::{DEFAULT_PIXELS_PER_DEGREE, FlipMap, flip_to_reference, ldr_flip};

use crate::image_io::{ImageError, ImageFormat, load_linear_image};
use crate::math::color::luminance;
use glam::Vec3;
use serde::Serialize;
use std::path::Path;

/// The relMSE denominator's floor: `(a - b)^2 / (b^2 + EPS)`. It keeps black reference
/// pixels from dividing by zero; 0.01 is the usual choice in rendering papers (Rousselle et
/// al. 2011), a tenth of display white squared.
pub const REL_MSE_EPSILON: f64 = 0.01;

/// A linear RGB image, row-major, pixel (0, 0) top left.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Vec3>,
    /// Whether the values came from an 8-bit display-referred file (PNG): they are then
    /// limited to [0, 1] and quantised, which [`compare_to_reference`] takes into account.
    pub eight_bit: bool,
}

impl Image {
    /// Reads a PNG (sRGB decoded to linear) or an EXR (linear float).
    pub fn load(path: &Path) -> Result<Image, ImageError> {
        let format = ImageFormat::from_path(path).ok_or_else(|| ImageError {
            path: path.to_path_buf(),
            message: "unknown image extension; use .png or .exr".into(),
        })?;
        let (width, height, pixels) = load_linear_image(path)?;
        Ok(Image {
            width,
            height,
            pixels,
            eight_bit: format == ImageFormat::Png,
        })
    }
}

/// Why two images cannot be compared.
#[derive(Clone, Debug, PartialEq)]
pub enum CompareError {
    /// The sizes differ: (width, height) of the image, then of the reference.
    SizeMismatch {
        image: (u32, u32),
        reference: (u32, u32),
    },
    /// A pixel buffer does not hold width x height pixels.
    BadBuffer {
        expected: usize,
        found: usize,
    },
    /// A value is NaN or infinite (an EXR can hold them): the metrics would be meaningless.
    NotFinite {
        x: u32,
        y: u32,
    },
    Empty,
    /// FLIP's viewing condition is not finite, or not in (0, [`flip::MAX_PIXELS_PER_DEGREE`]].
    PixelsPerDegree(f32),
}

impl std::fmt::Display for CompareError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CompareError::SizeMismatch { image, reference } => write!(
                f,
                "the sizes differ: the image is {}x{}, the reference {}x{}",
                image.0, image.1, reference.0, reference.1
            ),
            CompareError::BadBuffer { expected, found } => {
                write!(f, "the image holds {found} pixels, its size says {expected}")
            }
            CompareError::NotFinite { x, y } => write!(f, "pixel ({x}, {y}) is NaN or infinite"),
            CompareError::Empty => write!(f, "the images are empty"),
            CompareError::PixelsPerDegree(ppd) => write!(
                f,
                "pixels per degree must be above 0 and at most {}, not {ppd}",
                flip::MAX_PIXELS_PER_DEGREE
            ),
        }
    }
}

impl std::error::Error for CompareError {}

/// Error metrics of an image against a reference, over every pixel and channel.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// Root mean squared difference, `sqrt(mean((a - b)^2))` over pixels and RGB channels.
    pub rmse: f64,
    /// Mean relative squared error, `mean((a - b)^2 / (b^2 + 0.01))`, b the reference.
    pub rel_mse: f64,
    /// Peak signal-to-noise ratio in dB for a peak of 1.0 (display white): `20 log10(1 / rmse)`;
    /// `None` (JSON `null`) for identical images, where it is infinite.
    pub psnr_db: Option<f64>,
    /// The largest absolute difference of any channel of any pixel.
    pub max_abs_diff: f64,
    pub width: u32,
    pub height: u32,
}

/// Half an 8-bit sRGB step at white in linear units (the decode's slope at 1 is
/// 2.4 / 1.055): the largest error quantising a value in [0, 1] to a PNG can introduce.
pub const EIGHT_BIT_TOLERANCE: f64 = 2.4 / 1.055 * 0.5 / 255.0;

fn check(width: u32, height: u32, a: &[Vec3], b: &[Vec3]) -> Result<(), CompareError> {
    let expected = width as usize * height as usize;
    if expected == 0 {
        return Err(CompareError::Empty);
    }
    for p in [a, b] {
        if p.len() != expected {
            return Err(CompareError::BadBuffer {
                expected,
                found: p.len(),
            });
        }
        if let Some(i) = p.iter().position(|c| !c.is_finite()) {
            return Err(CompareError::NotFinite {
                x: (i % width as usize) as u32,
                y: (i / width as usize) as u32,
            });
        }
    }
    Ok(())
}

/// The metrics of `image` against `reference` (both linear, `width x height`).
pub fn metrics(width: u32, height: u32, image: &[Vec3], reference: &[Vec3]) -> Result<Metrics, CompareError> {
    check(width, height, image, reference)?;
    let (mut se, mut rel, mut max) = (0.0f64, 0.0f64, 0.0f64);
    for (a, b) in image.iter().zip(reference) {
        for (x, y) in a.to_array().into_iter().zip(b.to_array()) {
            let d = f64::from(x) - f64::from(y);
            se += d * d;
            rel += d * d / (f64::from(y) * f64::from(y) + REL_MSE_EPSILON);
            max = max.max(d.abs());
        }
    }
    let n = 3.0 * image.len() as f64;
    let rmse = (se / n).sqrt();
    Ok(Metrics {
        rmse,
        rel_mse: rel / n,
        psnr_db: (rmse > 0.0).then(|| -20.0 * rmse.log10()),
        max_abs_diff: max,
        width,
        height,
    })
}

/// Compares `image` with `reference`, first bringing `image` to what the reference could
/// hold: when the reference is 8-bit (PNG) the image is clamped to [0, 1], as writing it to a
/// PNG would. Quantisation error remains, at most [`EIGHT_BIT_TOLERANCE`] per channel.
pub fn compare_to_reference(image: &Image, reference: &Image) -> Result<Metrics, CompareError> {
    same_size(image, reference)?;
    if reference.eight_bit && !image.eight_bit {
        let clamped = clamp_unit(&image.pixels);
        metrics(image.width, image.height, &clamped, &reference.pixels)
    } else {
        metrics(image.width, image.height, &image.pixels, &reference.pixels)
    }
}

fn same_size(image: &Image, reference: &Image) -> Result<(), CompareError> {
    if (image.width, image.height) != (reference.width, reference.height) {
        return Err(CompareError::SizeMismatch {
            image: (image.width, image.height),
            reference: (reference.width, reference.height),
        });
    }
    Ok(())
}

/// Each channel clamped to [0, 1].
pub fn clamp_unit(pixels: &[Vec3]) -> Vec<Vec3> {
    pixels.iter().map(|c| c.clamp(Vec3::ZERO, Vec3::ONE)).collect()
}

/// The ramp of the heat map, from no difference (black) through purple, red and orange to
/// pale yellow (the full scale): the "inferno" colour map's key points, perceptually ordered.
const RAMP: [[f32; 3]; 5] = [
    [0.0, 0.0, 4.0],
    [87.0, 16.0, 110.0],
    [188.0, 55.0, 84.0],
    [249.0, 142.0, 9.0],
    [252.0, 255.0, 164.0],
];

/// The ramp's sRGB 8-bit colour at `t` in [0, 1] (clamped).
pub fn ramp_color(t: f32) -> [u8; 3] {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 1.0 };
    let s = t * (RAMP.len() - 1) as f32;
    let i = (s.floor() as usize).min(RAMP.len() - 2);
    let f = s - i as f32;
    let (a, b) = (RAMP[i], RAMP[i + 1]);
    [0, 1, 2].map(|k| (a[k] + (b[k] - a[k]) * f).round() as u8)
}

/// A difference heat map: per pixel, the luminance of `|a - b|` divided by `scale`, through
/// [`ramp_color`].
#[derive(Clone, Debug, PartialEq)]
pub struct DiffHeatMap {
    pub width: u32,
    pub height: u32,
    /// sRGB 8-bit RGB, row-major.
    pub rgb: Vec<u8>,
    /// The difference luminance (linear units) shown at the top of the ramp.
    pub scale: f32,
}

/// The share of pixels the automatic heat-map scale keeps below full ramp: the scale is this
/// quantile of the difference luminance, so a few fireflies or specular highlights saturate
/// instead of turning every other difference black.
pub const AUTO_SCALE_QUANTILE: f64 = 0.99;

/// The automatic heat-map scale of per-pixel differences: their [`AUTO_SCALE_QUANTILE`]
/// quantile, or the largest difference when fewer than 1% of the pixels differ at all (0 for
/// identical images).
pub fn auto_scale(diff: &[f32]) -> f32 {
    if diff.is_empty() {
        return 0.0;
    }
    let mut v = diff.to_vec();
    let k = ((AUTO_SCALE_QUANTILE * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    let (_, q, _) = v.select_nth_unstable_by(k, f32::total_cmp);
    let q = *q;
    if q > 0.0 {
        q
    } else {
        diff.iter().copied().fold(0.0, f32::max)
    }
}

/// The heat map of `image` against `reference`. `scale` is the difference luminance shown at
/// full ramp (larger differences saturate); `None` picks [`auto_scale`] (an all-black map
/// with a scale of 0 when the images are identical).
pub fn heat_map(
    width: u32,
    height: u32,
    image: &[Vec3],
    reference: &[Vec3],
    scale: Option<f32>,
) -> Result<DiffHeatMap, CompareError> {
    check(width, height, image, reference)?;
    let diff: Vec<f32> = image
        .iter()
        .zip(reference)
        .map(|(a, b)| luminance((*a - *b).abs()))
        .collect();
    let scale = scale.unwrap_or_else(|| auto_scale(&diff));
    let inv = if scale > 0.0 { 1.0 / scale } else { 0.0 };
    let rgb = diff.iter().flat_map(|&d| ramp_color(d * inv)).collect();
    Ok(DiffHeatMap {
        width,
        height,
        rgb,
        scale,
    })
}

/// The heat map of [`compare_to_reference`]'s comparison (the image clamped to [0, 1] for an
/// 8-bit reference).
pub fn heat_map_to_reference(
    image: &Image,
    reference: &Image,
    scale: Option<f32>,
) -> Result<DiffHeatMap, CompareError> {
    same_size(image, reference)?;
    if reference.eight_bit && !image.eight_bit {
        let clamped = clamp_unit(&image.pixels);
        heat_map(image.width, image.height, &clamped, &reference.pixels, scale)
    } else {
        heat_map(image.width, image.height, &image.pixels, &reference.pixels, scale)
    }
}

impl DiffHeatMap {
    /// Writes the map as an 8-bit PNG, atomically.
    pub fn save_png(&self, path: &Path) -> Result<(), ImageError> {
        use image::ImageEncoder;
        let err = |message: String| ImageError {
            path: path.to_path_buf(),
            message,
        };
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(&self.rgb, self.width, self.height, image::ExtendedColorType::Rgb8)
            .map_err(|e| err(e.to_string()))?;
        crate::atomic_file::write_atomically(path, &out).map_err(|e| err(format!("cannot write: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_images_have_zero_error() {
        let a = vec![Vec3::new(0.2, 0.5, 0.9); 6];
        let m = metrics(3, 2, &a, &a).expect("same size");
        assert_eq!((m.rmse, m.rel_mse, m.max_abs_diff, m.psnr_db), (0.0, 0.0, 0.0, None));
    }

    #[test]
    fn rmse_by_hand() {
        // Two pixels; differences per channel (0.5, 0, 0) and (0, 0, 1): squared sum 1.25
        // over 6 values.
        let a = [Vec3::new(0.5, 0.0, 0.0), Vec3::new(0.0, 0.0, 1.0)];
        let b = [Vec3::ZERO, Vec3::ZERO];
        let m = metrics(2, 1, &a, &b).expect("same size");
        assert!((m.rmse - (1.25f64 / 6.0).sqrt()).abs() < 1e-12);
        assert!((m.rel_mse - 1.25 / 0.01 / 6.0).abs() < 1e-9);
        assert_eq!(m.max_abs_diff, 1.0);
        let psnr = m.psnr_db.expect("finite");
        assert!((psnr + 20.0 * (1.25f64 / 6.0).sqrt().log10()).abs() < 1e-9);
    }

    #[test]
    fn wrong_sizes_and_values_are_errors() {
        let a = vec![Vec3::ONE; 4];
        assert_eq!(
            metrics(2, 2, &a, &a[..3]),
            Err(CompareError::BadBuffer { expected: 4, found: 3 })
        );
        let mut b = a.clone();
        b[3] = Vec3::new(f32::NAN, 0.0, 0.0);
        assert_eq!(metrics(2, 2, &a, &b), Err(CompareError::NotFinite { x: 1, y: 1 }));
        let img = |w, h| Image {
            width: w,
            height: h,
            pixels: vec![Vec3::ZERO; (w * h) as usize],
            eight_bit: false,
        };
        let e = compare_to_reference(&img(2, 2), &img(4, 1)).expect_err("mismatch");
        assert_eq!(e.to_string(), "the sizes differ: the image is 2x2, the reference 4x1");
    }

    #[test]
    fn an_eight_bit_reference_clamps_the_image() {
        let image = Image {
            width: 1,
            height: 1,
            pixels: vec![Vec3::new(3.0, 0.5, 0.0)],
            eight_bit: false,
        };
        let reference = Image {
            pixels: vec![Vec3::new(1.0, 0.5, 0.0)],
            eight_bit: true,
            ..image.clone()
        };
        assert_eq!(compare_to_reference(&image, &reference).expect("ok").rmse, 0.0);
        let exr = Image {
            eight_bit: false,
            ..reference
        };
        assert!((compare_to_reference(&image, &exr).expect("ok").max_abs_diff - 2.0).abs() < 1e-6);
    }

    #[test]
    fn auto_scale_is_the_99th_percentile_or_the_largest_difference() {
        // 1000 pixels: 985 differ by 0.1, 10 by 0.2, 5 fireflies by 50.
        let mut d = vec![0.1f32; 985];
        d.extend([0.2; 10]);
        d.extend([50.0; 5]);
        assert_eq!(auto_scale(&d), 0.2);
        // Only 3 of 1000 pixels differ: the largest difference.
        let mut d = vec![0.0f32; 997];
        d.extend([0.3, 0.7, 0.5]);
        assert_eq!(auto_scale(&d), 0.7);
        assert_eq!(auto_scale(&[0.0; 4]), 0.0);
    }

    #[test]
    fn heat_map_scales_to_the_largest_difference() {
        let a = [Vec3::ZERO, Vec3::splat(0.5), Vec3::ONE];
        let b = [Vec3::ZERO; 3];
        let m = heat_map(3, 1, &a, &b, None).expect("ok");
        assert!((m.scale - 1.0).abs() < 1e-6);
        assert_eq!(&m.rgb[0..3], &ramp_color(0.0));
        assert_eq!(&m.rgb[3..6], &ramp_color(0.5));
        assert_eq!(&m.rgb[6..9], &[252, 255, 164]);
        // The ramp's luminance rises monotonically (it reads as "more difference").
        let lum = |c: [u8; 3]| 0.2126 * c[0] as f32 + 0.7152 * c[1] as f32 + 0.0722 * c[2] as f32;
        for k in 0..100 {
            assert!(lum(ramp_color(k as f32 / 100.0)) <= lum(ramp_color((k + 1) as f32 / 100.0)) + 0.5);
        }
        let same = heat_map(3, 1, &b, &b, None).expect("ok");
        assert_eq!(same.scale, 0.0);
        assert!(same.rgb.chunks(3).all(|c| c == ramp_color(0.0)));
    }
}
