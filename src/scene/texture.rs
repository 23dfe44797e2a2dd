//! Image textures for a material's colour (`albedo_texture`, `map_Kd` in MTL; emission) and
//! data (roughness and metallic; the alpha of a cut-out): decoded once to linear RGB, sampled
//! with bilinear filtering and repeat, clamp or mirror wrapping.
//! Filtering across a pixel footprint comes from the anti-aliasing samples (every sample looks
//! up its own point); there are no mipmaps. Environment maps are decoded here too
//! ([`load_radiance_image`]), without the clamp to [0, 1] a reflectance gets.
//!
//! Conventions: `(u, v) = (0, 0)` is the image's bottom-left corner and `v` grows upward (OBJ's
//! convention); texel centres sit at `(i + 0.5) / width`. 8- and 16-bit images are sRGB-encoded
//! and decoded to linear here (the crate's colour convention); floating-point images (EXR) are
//! already linear. Data textures ([`TextureRead::Data`]) read integer texels as value / 255,
//! and an image's alpha channel is read only for cut-outs ([`TextureRead::Alpha`]).

use crate::math::color::{srgb_decode, srgb8_table};
use crate::scene_desc::TextureWrap;
use glam::{Vec2, Vec3};
use std::path::Path;
use std::sync::Arc;

/// Largest texture side accepted; bigger files are refused with a warning.
pub const MAX_TEXTURE_SIDE: u32 = 16384;
/// Bytes the decoder may allocate for one texture.
pub const MAX_TEXTURE_BYTES: u64 = 1 << 30;

/// Texel storage: 8-bit sRGB (decoded through a table when sampled, 3 bytes a texel), 8-bit
/// linear (a value over 255: data textures such as glTF's metallic-roughness and alpha), or
/// linear floats (12 bytes a texel) for high-bit-depth and float images.
#[derive(Clone, Debug, PartialEq)]
enum Texels {
    Srgb8(Vec<[u8; 3]>),
    Unorm8(Vec<[u8; 3]>),
    Linear(Vec<Vec3>),
}

/// What a material takes from an image file: its colour (sRGB), its data (linear: roughness
/// and metallic), or its alpha channel (a cut-out's).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TextureRead {
    Colour = 0,
    Data = 1,
    Alpha = 2,
}

/// How an image's integer texels are to be read: as sRGB-encoded colour (albedo, emission) or
/// as linear data (roughness, metallic, alpha). Float images are linear either way.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Encoding {
    Srgb,
    Linear,
}

/// A decoded image texture.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    width: u32,
    height: u32,
    texels: Texels,
    /// Where the texture came from, for messages and the viewer.
    pub label: String,
}

/// A material's texture: the image and how coordinates outside [0, 1] wrap (in u, then v).
#[derive(Clone, Debug)]
pub struct TextureMap {
    pub texture: Arc<Texture>,
    pub wrap: [TextureWrap; 2],
    /// The lookup uses `uv * scale + offset` (MTL `-s`, `-o`; `texture_scale`, `texture_offset`).
    pub scale: Vec2,
    pub offset: Vec2,
}

impl PartialEq for TextureMap {
    /// Two maps are the same when they use the same decoded image (by identity: comparing
    /// texels would cost a pass over the image on every scene comparison) and wrap alike.
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.texture, &other.texture)
            && (self.wrap, self.scale, self.offset) == (other.wrap, other.scale, other.offset)
    }
}

impl TextureMap {
    /// A map of `texture` with the identity lookup, wrapping alike in u and v.
    pub fn new(texture: Arc<Texture>, wrap: TextureWrap) -> Self {
        Self {
            texture,
            wrap: [wrap; 2],
            scale: Vec2::ONE,
            offset: Vec2::ZERO,
        }
    }

    /// The linear RGB value at `uv`.
    #[inline]
    pub fn sample(&self, uv: Vec2) -> Vec3 {
        self.texture.bilinear_wrapped(uv * self.scale + self.offset, self.wrap)
    }

    /// The same lookup into another image (a material's alpha beside its colour).
    pub fn with_texture(&self, texture: Arc<Texture>) -> Self {
        Self {
            texture,
            ..self.clone()
        }
    }
}

/// Decodes an image file within the texture limits: the header first, so a file claiming
/// absurd dimensions is refused with its size named before any texel memory is reserved.
fn decode_image(path: &Path) -> Result<image::DynamicImage, String> {
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot open: {e}"))?;
    if !meta.is_file() {
        return Err("not a regular file".into());
    }
    let (w, h) = image::image_dimensions(path).map_err(|e| format!("cannot read: {e}"))?;
    check_header(w, h)?;
    let reader = image::ImageReader::open(path)
        .map_err(|e| format!("cannot open: {e}"))?
        .with_guessed_format()
        .map_err(|e| format!("cannot read: {e}"))?;
    decode_limited(reader)
}

/// [`decode_image`] for an image held in memory (one embedded in a glTF file), the format
/// guessed from its first bytes.
fn decode_image_bytes(bytes: &[u8]) -> Result<image::DynamicImage, String> {
    let open = || {
        image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| format!("cannot read: {e}"))
    };
    let (w, h) = open()?.into_dimensions().map_err(|e| format!("cannot read: {e}"))?;
    check_header(w, h)?;
    decode_limited(open()?)
}

fn check_header(w: u32, h: u32) -> Result<(), String> {
    if w > MAX_TEXTURE_SIDE || h > MAX_TEXTURE_SIDE {
        return Err(format!("{w}x{h} texels, above the limit of {MAX_TEXTURE_SIDE} a side"));
    }
    Ok(())
}

fn decode_limited<R: std::io::BufRead + std::io::Seek>(
    mut reader: image::ImageReader<R>,
) -> Result<image::DynamicImage, String> {
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_TEXTURE_SIDE);
    limits.max_image_height = Some(MAX_TEXTURE_SIDE);
    limits.max_alloc = Some(MAX_TEXTURE_BYTES);
    reader.limits(limits);
    reader.decode().map_err(|e| format!("cannot decode: {e}"))
}

/// An image's texels as linear RGB, rows top to bottom, unclamped: floating-point images
/// (EXR, HDR) as stored, 8- and 16-bit ones decoded from sRGB.
fn linear_texels(img: image::DynamicImage) -> Vec<Vec3> {
    use image::DynamicImage as D;
    match img {
        D::ImageRgb32F(_) | D::ImageRgba32F(_) => img.into_rgb32f().pixels().map(|p| Vec3::from(p.0)).collect(),
        D::ImageLuma8(_) | D::ImageLumaA8(_) | D::ImageRgb8(_) | D::ImageRgba8(_) => {
            let lut = srgb8_table();
            img.into_rgb8()
                .pixels()
                .map(|p| Vec3::from(p.0.map(|c| lut[c as usize])))
                .collect()
        }
        // 16-bit integer images are sRGB-encoded like 8-bit ones; decode them exactly.
        _ => img
            .into_rgb16()
            .pixels()
            .map(|p| Vec3::from(p.0.map(|c| srgb_decode(c as f32 / 65535.0))))
            .collect(),
    }
}

/// A radiance image (an environment map): its size and linear texels, rows top to bottom,
/// unclamped (HDR and EXR values are radiance, not reflectance). Same formats and limits as
/// [`Texture::load`].
pub fn load_radiance_image(path: &Path) -> Result<(u32, u32, Vec<Vec3>), String> {
    let img = decode_image(path)?;
    let (w, h) = (img.width(), img.height());
    Ok((w, h, linear_texels(img)))
}

impl Texture {
    /// A texture from 8-bit sRGB texels, rows top to bottom.
    pub fn from_srgb8(width: u32, height: u32, texels: Vec<[u8; 3]>, label: &str) -> Result<Self, String> {
        check_size(width, height, texels.len())?;
        Ok(Self {
            width,
            height,
            texels: Texels::Srgb8(texels),
            label: label.to_string(),
        })
    }

    /// A texture from linear RGB texels, rows top to bottom. Non-finite or negative values
    /// become 0, and values are clamped to 1: a texture is a reflectance.
    pub fn from_linear(width: u32, height: u32, texels: Vec<Vec3>, label: &str) -> Result<Self, String> {
        check_size(width, height, texels.len())?;
        let texels = texels
            .into_iter()
            .map(|t| {
                Vec3::from(
                    t.to_array()
                        .map(|c| if c.is_finite() { c.clamp(0.0, 1.0) } else { 0.0 }),
                )
            })
            .collect();
        Ok(Self {
            width,
            height,
            texels: Texels::Linear(texels),
            label: label.to_string(),
        })
    }

    /// Reads a PNG, JPEG, EXR or Radiance HDR file as sRGB colour. The error says why, for a
    /// warning that names the file.
    pub fn load(path: &Path) -> Result<Self, String> {
        Self::from_image(decode_image(path)?, &path.display().to_string(), Encoding::Srgb)
    }

    /// Decodes an image held in memory (PNG, JPEG, EXR or HDR, told apart by their first
    /// bytes) as sRGB colour, with the same limits as [`Texture::load`]; `label` names it in
    /// messages.
    pub fn from_encoded(bytes: &[u8], label: &str) -> Result<Self, String> {
        Self::from_image(decode_image_bytes(bytes)?, label, Encoding::Srgb)
    }

    /// Image file `path` read as `how` says; Ok(None) for an alpha channel it lacks.
    pub fn load_for(path: &Path, how: TextureRead) -> Result<Option<Arc<Self>>, String> {
        let label = path.display().to_string();
        Self::read_image(decode_image(path)?, &label, how)
    }

    /// [`Texture::load_for`] for an image held in memory.
    pub fn from_encoded_for(bytes: &[u8], label: &str, how: TextureRead) -> Result<Option<Arc<Self>>, String> {
        Self::read_image(decode_image_bytes(bytes)?, label, how)
    }

    fn read_image(img: image::DynamicImage, label: &str, how: TextureRead) -> Result<Option<Arc<Self>>, String> {
        match how {
            TextureRead::Colour => Self::from_image(img, label, Encoding::Srgb).map(|t| Some(Arc::new(t))),
            TextureRead::Data => Self::from_image(img, label, Encoding::Linear).map(|t| Some(Arc::new(t))),
            TextureRead::Alpha => Self::alpha_of(img, label).map(|t| t.map(Arc::new)),
        }
    }

    fn alpha_of(img: image::DynamicImage, label: &str) -> Result<Option<Self>, String> {
        if !img.color().has_alpha() {
            return Ok(None);
        }
        let (w, h) = (img.width(), img.height());
        let texels = img.into_rgba8().pixels().map(|p| [p.0[3]; 3]).collect();
        check_size(w, h, w as usize * h as usize)?;
        Ok(Some(Self {
            width: w,
            height: h,
            texels: Texels::Unorm8(texels),
            label: format!("{label} (alpha)"),
        }))
    }

    fn from_image(img: image::DynamicImage, label: &str, encoding: Encoding) -> Result<Self, String> {
        let (w, h) = (img.width(), img.height());
        use image::DynamicImage as D;
        match img {
            D::ImageLuma8(_) | D::ImageLumaA8(_) | D::ImageRgb8(_) | D::ImageRgba8(_) => {
                let rgb = img.into_rgb8();
                let texels: Vec<[u8; 3]> = rgb.pixels().map(|p| p.0).collect();
                match encoding {
                    Encoding::Srgb => Self::from_srgb8(w, h, texels, label),
                    Encoding::Linear => {
                        check_size(w, h, texels.len())?;
                        Ok(Self {
                            width: w,
                            height: h,
                            texels: Texels::Unorm8(texels),
                            label: label.to_string(),
                        })
                    }
                }
            }
            D::ImageRgb32F(_)
            | D::ImageRgba32F(_)
            | D::ImageLuma16(_)
            | D::ImageLumaA16(_)
            | D::ImageRgb16(_)
            | D::ImageRgba16(_)
                if encoding == Encoding::Linear =>
            {
                let texels = img.into_rgb32f().pixels().map(|p| Vec3::from(p.0)).collect();
                Self::from_linear(w, h, texels, label)
            }
            _ => Self::from_linear(w, h, linear_texels(img), label),
        }
    }

    /// The same image with every texel multiplied by `factor` (linear RGB, each >= 0): a glTF
    /// base colour, roughness or emissive factor applied once, at load, since a Glint texture
    /// replaces the material's value rather than multiplying it.
    pub fn scaled(&self, factor: Vec3) -> Self {
        let texels = (0..self.height)
            .flat_map(|y| (0..self.width).map(move |x| (x, y)))
            .map(|(x, y)| self.texel(x, y) * factor)
            .collect();
        Self {
            width: self.width,
            height: self.height,
            texels: Texels::Linear(texels),
            label: self.label.clone(),
        }
    }

    /// The mean of every texel (linear).
    pub fn mean(&self) -> Vec3 {
        let mut sum = glam::DVec3::ZERO;
        for y in 0..self.height {
            for x in 0..self.width {
                sum += self.texel(x, y).as_dvec3();
            }
        }
        (sum / (self.width as f64 * self.height as f64)).as_vec3()
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// Bytes of texel data.
    pub fn memory_bytes(&self) -> usize {
        match &self.texels {
            Texels::Srgb8(t) | Texels::Unorm8(t) => t.len() * 3,
            Texels::Linear(t) => t.len() * 12,
        }
    }

    /// The linear value of texel (x, y), row 0 at the top.
    #[inline]
    pub fn texel(&self, x: u32, y: u32) -> Vec3 {
        let i = (y * self.width + x) as usize;
        match &self.texels {
            Texels::Srgb8(t) => {
                let lut = srgb8_table();
                Vec3::from(t[i].map(|c| lut[c as usize]))
            }
            Texels::Unorm8(t) => Vec3::from(t[i].map(|c| c as f32 * (1.0 / 255.0))),
            Texels::Linear(t) => t[i],
        }
    }

    /// Bilinear interpolation of the four texels around `uv` (in linear space), wrapping
    /// coordinates outside [0, 1] by `wrap`. Non-finite coordinates read texel (0, 0).
    #[inline]
    pub fn bilinear(&self, uv: Vec2, wrap: TextureWrap) -> Vec3 {
        self.bilinear_wrapped(uv, [wrap; 2])
    }

    /// [`Texture::bilinear`] wrapping u and v each its own way (glTF samplers' `wrapS`, `wrapT`).
    #[inline]
    pub fn bilinear_wrapped(&self, uv: Vec2, wrap: [TextureWrap; 2]) -> Vec3 {
        let (w, h) = (self.width as f32, self.height as f32);
        // Continuous texel coordinates with texel centres at integers; v flipped so that
        // v = 1 is row 0.
        let x = uv.x * w - 0.5;
        let y = (1.0 - uv.y) * h - 0.5;
        if !x.is_finite() || !y.is_finite() {
            return self.texel(0, 0);
        }
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let ix = [
            wrap_index(x0, self.width, wrap[0]),
            wrap_index(x0 + 1.0, self.width, wrap[0]),
        ];
        let iy = [
            wrap_index(y0, self.height, wrap[1]),
            wrap_index(y0 + 1.0, self.height, wrap[1]),
        ];
        let top = self.texel(ix[0], iy[0]).lerp(self.texel(ix[1], iy[0]), fx);
        let bottom = self.texel(ix[0], iy[1]).lerp(self.texel(ix[1], iy[1]), fx);
        top.lerp(bottom, fy)
    }
}

/// The texel index for integer coordinate `i` (as a float, possibly far outside the image).
#[inline]
fn wrap_index(i: f32, n: u32, wrap: TextureWrap) -> u32 {
    let nf = n as f32;
    let k = match wrap {
        TextureWrap::Repeat => i - (i / nf).floor() * nf,
        TextureWrap::Clamp => i.clamp(0.0, nf - 1.0),
        // Period 2n: texels 0..n-1 then n-1..0 (OpenGL's MIRRORED_REPEAT).
        TextureWrap::Mirror => {
            let k = i - (i / (2.0 * nf)).floor() * (2.0 * nf);
            if k >= nf { 2.0 * nf - 1.0 - k } else { k }
        }
    };
    // `rem` can round up to exactly n for tiny negative i; the min keeps it in range.
    (k as u32).min(n - 1)
}

fn check_size(width: u32, height: u32, len: usize) -> Result<(), String> {
    if width == 0 || height == 0 {
        return Err(format!("{width}x{height}: an empty image"));
    }
    if width > MAX_TEXTURE_SIDE || height > MAX_TEXTURE_SIDE {
        return Err(format!(
            "{width}x{height}: larger than {MAX_TEXTURE_SIDE} texels a side"
        ));
    }
    if len != width as usize * height as usize {
        return Err(format!(
            "{width}x{height} needs {} texels, got {len}",
            width as usize * height as usize
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient() -> Texture {
        // 2x2: linear values chosen so that bilinear results are easy to state.
        let t = vec![Vec3::splat(0.0), Vec3::splat(0.2), Vec3::splat(0.4), Vec3::splat(0.6)];
        Texture::from_linear(2, 2, t, "g").expect("valid")
    }

    #[test]
    fn texel_centres_return_texels_and_midpoints_blend() {
        let t = gradient();
        // Top-left texel centre is (0.25, 0.75) in uv (v up).
        assert_eq!(t.bilinear(Vec2::new(0.25, 0.75), TextureWrap::Clamp), Vec3::splat(0.0));
        assert_eq!(t.bilinear(Vec2::new(0.75, 0.25), TextureWrap::Clamp), Vec3::splat(0.6));
        let mid = t.bilinear(Vec2::new(0.5, 0.5), TextureWrap::Clamp);
        assert!((mid - Vec3::splat(0.3)).abs().max_element() < 1e-6, "{mid}");
    }

    #[test]
    fn repeat_wraps_and_clamp_holds_the_edge() {
        let t = gradient();
        // uv (0, 0.75) lies halfway between the left texel and, wrapped, the right one.
        let r = t.bilinear(Vec2::new(0.0, 0.75), TextureWrap::Repeat);
        assert!((r - Vec3::splat(0.1)).abs().max_element() < 1e-6, "{r}");
        let c = t.bilinear(Vec2::new(0.0, 0.75), TextureWrap::Clamp);
        assert_eq!(c, Vec3::splat(0.0));
        // Whole periods away give the same value; far-away and non-finite inputs stay in range.
        let a = t.bilinear(Vec2::new(0.3, 0.6), TextureWrap::Repeat);
        let b = t.bilinear(Vec2::new(-6.7, 13.6), TextureWrap::Repeat);
        assert!((a - b).abs().max_element() < 1e-5, "{a} {b}");
        let _ = t.bilinear(Vec2::new(-1e30, 1e30), TextureWrap::Repeat);
        assert_eq!(t.bilinear(Vec2::new(f32::NAN, 0.5), TextureWrap::Repeat), Vec3::ZERO);
    }

    #[test]
    fn mirror_reflects_at_each_edge() {
        // A 4x1 ramp: index i maps to i, then back down across the next period.
        let idx = |i: f32| wrap_index(i, 4, TextureWrap::Mirror);
        let got: Vec<u32> = (-4..12).map(|i| idx(i as f32)).collect();
        assert_eq!(got, [3, 2, 1, 0, 0, 1, 2, 3, 3, 2, 1, 0, 0, 1, 2, 3]);
        assert!(idx(-1e30) < 4 && idx(1e30) < 4);
        let t = gradient();
        // Per-axis wrapping: u clamps while v repeats.
        let v = t.bilinear_wrapped(Vec2::new(-0.5, 0.75 + 3.0), [TextureWrap::Clamp, TextureWrap::Repeat]);
        assert_eq!(v, Vec3::splat(0.0));
    }

    #[test]
    fn linear_encoding_and_alpha_read_integer_texels_as_data() {
        let mut png = Vec::new();
        let img = image::RgbaImage::from_raw(2, 1, vec![255, 128, 0, 64, 10, 20, 30, 255]).expect("size");
        image::DynamicImage::ImageRgba8(img)
            .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .expect("encode");
        let lin = Texture::from_encoded_for(&png, "l", TextureRead::Data)
            .expect("decodes")
            .expect("colour");
        assert!(
            (lin.texel(0, 0) - Vec3::new(1.0, 128.0 / 255.0, 0.0))
                .abs()
                .max_element()
                < 1e-6
        );
        let srgb = Texture::from_encoded(&png, "s").expect("decodes");
        assert!(srgb.texel(0, 0).y < 0.25, "sRGB 128 is about 0.216 linear");
        let alpha = Texture::from_encoded_for(&png, "a", TextureRead::Alpha)
            .expect("decodes")
            .expect("has alpha");
        assert!((alpha.texel(0, 0).x - 64.0 / 255.0).abs() < 1e-6);
        assert_eq!(alpha.texel(1, 0), Vec3::ONE);
        let mut rgb = Vec::new();
        image::DynamicImage::ImageRgb8(image::RgbImage::new(1, 1))
            .write_to(&mut std::io::Cursor::new(&mut rgb), image::ImageFormat::Png)
            .expect("encode");
        assert!(
            Texture::from_encoded_for(&rgb, "n", TextureRead::Alpha)
                .expect("decodes")
                .is_none()
        );
    }

    #[test]
    fn srgb_texels_decode_to_linear() {
        let t = Texture::from_srgb8(1, 1, vec![[255, 188, 0]], "s").expect("valid");
        let v = t.texel(0, 0);
        assert_eq!(v.x, 1.0);
        // sRGB 188/255 = 0.7373 decodes to 0.5029.
        assert!((v.y - 0.50289).abs() < 1e-4, "{v}");
        assert_eq!(v.z, 0.0);
    }

    #[test]
    fn bad_sizes_are_refused() {
        assert!(Texture::from_srgb8(0, 1, vec![], "z").is_err());
        assert!(Texture::from_srgb8(2, 2, vec![[0; 3]; 3], "short").is_err());
        let t = Texture::from_linear(1, 1, vec![Vec3::new(f32::NAN, -1.0, 7.0)], "n").expect("valid");
        assert_eq!(t.texel(0, 0), Vec3::new(0.0, 0.0, 1.0));
    }
}
