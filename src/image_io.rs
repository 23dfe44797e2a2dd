//! Image output: sRGB 8-bit PNG and linear float EXR, written atomically
//! ([`crate::atomic_file`]) so a crash never leaves a half-written file. Also the reader used
//! to compare against reference images.

use crate::math::color::to_srgb8;
use glam::Vec3;
use std::path::{Path, PathBuf};

/// An image I/O failure, naming the file.
#[derive(Debug)]
pub struct ImageError {
    pub path: PathBuf,
    pub message: String,
}

impl std::fmt::Display for ImageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.message)
    }
}

impl std::error::Error for ImageError {}

/// The output formats, chosen by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    Png,
    Exr,
}

impl ImageFormat {
    pub fn from_path(path: &Path) -> Option<ImageFormat> {
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "png" => Some(ImageFormat::Png),
            "exr" => Some(ImageFormat::Exr),
            _ => None,
        }
    }
}

pub use crate::atomic_file::{temporary_path, write_atomically, write_atomically_with};

/// sRGB 8-bit RGB bytes of a linear image at `exposure_ev`.
pub fn to_srgb8_bytes(pixels: &[Vec3], exposure_ev: f32) -> Vec<u8> {
    let scale = exposure_ev.exp2();
    pixels.iter().flat_map(|&c| to_srgb8(c, scale)).collect()
}

/// PNG file bytes of a linear image (sRGB-encoded 8-bit).
pub fn encode_png(pixels: &[Vec3], width: u32, height: u32, exposure_ev: f32) -> Result<Vec<u8>, String> {
    let rgb = to_srgb8_bytes(pixels, exposure_ev);
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(&rgb, width, height, image::ExtendedColorType::Rgb8)
        .map_err(|e| e.to_string())?;
    Ok(out)
}

use image::ImageEncoder;

/// EXR file bytes of a linear image (32-bit float RGB, exposure applied).
pub fn encode_exr(pixels: &[Vec3], width: u32, height: u32, exposure_ev: f32) -> Result<Vec<u8>, String> {
    let scale = exposure_ev.exp2();
    let data: Vec<f32> = pixels.iter().flat_map(|c| (*c * scale).to_array()).collect();
    let buf = image::Rgb32FImage::from_raw(width, height, data).ok_or("image size mismatch")?;
    let mut out = std::io::Cursor::new(Vec::new());
    image::DynamicImage::ImageRgb32F(buf)
        .write_to(&mut out, image::ImageFormat::OpenExr)
        .map_err(|e| e.to_string())?;
    Ok(out.into_inner())
}

/// Writes a linear image as PNG or EXR (by extension), atomically.
pub fn save_image(path: &Path, pixels: &[Vec3], width: u32, height: u32, exposure_ev: f32) -> Result<(), ImageError> {
    let err = |message: String| ImageError {
        path: path.to_path_buf(),
        message,
    };
    let bytes = match ImageFormat::from_path(path) {
        Some(ImageFormat::Png) => encode_png(pixels, width, height, exposure_ev),
        Some(ImageFormat::Exr) => encode_exr(pixels, width, height, exposure_ev),
        None => return Err(err("unknown image extension; use .png or .exr".into())),
    }
    .map_err(&err)?;
    write_atomically(path, &bytes).map_err(|e| err(format!("cannot write: {e}")))
}

/// Reads a PNG (sRGB decoded to linear) or EXR (linear) into linear RGB.
pub fn load_linear_image(path: &Path) -> Result<(u32, u32, Vec<Vec3>), ImageError> {
    let err = |message: String| ImageError {
        path: path.to_path_buf(),
        message,
    };
    let img = image::open(path).map_err(|e| err(e.to_string()))?;
    let (w, h) = (img.width(), img.height());
    let px = match ImageFormat::from_path(path) {
        Some(ImageFormat::Exr) => img.to_rgb32f().pixels().map(|p| Vec3::from(p.0)).collect(),
        _ => img
            .to_rgb8()
            .pixels()
            .map(|p| Vec3::from(p.0.map(|c| crate::math::color::srgb_decode(c as f32 / 255.0))))
            .collect(),
    };
    Ok((w, h, px))
}
