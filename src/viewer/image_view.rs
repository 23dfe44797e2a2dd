//! The viewport image: the linear display values streamed by the worker, resolved to sRGB at
//! the current exposure and uploaded tile by tile with `TextureHandle::set_partial`. Exposure
//! changes re-resolve the stored linear image; they never re-trace.

use crate::tracer::film::to_srgb8;
use crate::tracer::render::Tile;
use egui::{Color32, ColorImage, TextureHandle, TextureOptions};
use glam::Vec3;

pub struct ImageView {
    pub width: u32,
    pub height: u32,
    /// Linear display values, row-major; what exports of the current accumulation write.
    pub linear: Vec<Vec3>,
    exposure_ev: f32,
    texture: Option<TextureHandle>,
    /// Tiles uploaded since creation (for tests and the status bar).
    pub tiles_uploaded: u64,
}

impl ImageView {
    pub fn new() -> Self {
        Self {
            width: 0,
            height: 0,
            linear: Vec::new(),
            exposure_ev: 0.0,
            texture: None,
            tiles_uploaded: 0,
        }
    }

    pub fn texture(&self) -> Option<&TextureHandle> {
        self.texture.as_ref()
    }

    fn srgb(&self, c: Vec3) -> Color32 {
        let [r, g, b] = to_srgb8(c, self.exposure_ev.exp2());
        Color32::from_rgb(r, g, b)
    }

    fn full_image(&self) -> ColorImage {
        let pixels = self.linear.iter().map(|&c| self.srgb(c)).collect();
        ColorImage::new([self.width as usize, self.height as usize], pixels)
    }

    /// Makes the image `width x height`, keeping the old content when the size is unchanged
    /// (a new generation paints over it, so the viewport never flashes black).
    pub fn ensure_size(&mut self, ctx: &egui::Context, width: u32, height: u32) {
        if self.texture.is_some() && (width, height) == (self.width, self.height) {
            return;
        }
        self.width = width;
        self.height = height;
        self.linear = vec![Vec3::ZERO; width as usize * height as usize];
        let img = self.full_image();
        self.texture = Some(ctx.load_texture("glint-viewport", img, TextureOptions::LINEAR));
    }

    /// Stores a tile's linear values and uploads its pixels.
    pub fn write_tile(&mut self, tile: Tile, pixels: &[Vec3]) {
        if tile.x1 > self.width || tile.y1 > self.height || pixels.len() as u64 != tile.pixel_count() {
            return;
        }
        let tw = tile.width() as usize;
        let mut colors = Vec::with_capacity(pixels.len());
        for (row, y) in (tile.y0..tile.y1).enumerate() {
            let start = y as usize * self.width as usize + tile.x0 as usize;
            let src = &pixels[row * tw..(row + 1) * tw];
            self.linear[start..start + tw].copy_from_slice(src);
            colors.extend(src.iter().map(|&c| self.srgb(c)));
        }
        if let Some(t) = &mut self.texture {
            let img = ColorImage::new([tw, tile.height() as usize], colors);
            t.set_partial([tile.x0 as usize, tile.y0 as usize], img, TextureOptions::LINEAR);
        }
        self.tiles_uploaded += 1;
    }

    /// Re-resolves the whole image at a new exposure (no re-trace).
    pub fn set_exposure(&mut self, exposure_ev: f32) {
        if exposure_ev == self.exposure_ev {
            return;
        }
        self.exposure_ev = exposure_ev;
        let img = self.full_image();
        if let Some(t) = &mut self.texture {
            t.set(img, TextureOptions::LINEAR);
        }
    }

    pub fn exposure_ev(&self) -> f32 {
        self.exposure_ev
    }

    /// The sRGB 8-bit colour shown at pixel (x, y).
    pub fn shown_color(&self, x: u32, y: u32) -> Option<Color32> {
        let c = *self.linear.get(y as usize * self.width as usize + x as usize)?;
        (x < self.width).then(|| self.srgb(c))
    }
}

impl Default for ImageView {
    fn default() -> Self {
        Self::new()
    }
}
