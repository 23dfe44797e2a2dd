//! The viewport image: the linear display values streamed by the worker (coarse previews at
//! anchor resolution, expanded here), resolved to sRGB at the current exposure and uploaded
//! tile by tile with `TextureHandle::set_partial`. Exposure changes re-resolve the stored
//! linear image; they never re-trace.

use crate::tracer::film::to_srgb8;
use crate::tracer::render::{Tile, TileGrid};
use crate::tracer::worker::tile_blocks;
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

    /// Stores a worker tile event's linear values and uploads its pixels. `values` holds one
    /// value per `stride`-pixel block ([`tile_blocks`] order; per pixel for stride 1): coarse
    /// previews arrive at anchor resolution and are expanded here, each block's colour
    /// resolved once. A malformed tile (outside the image, misaligned, wrong length) is
    /// ignored.
    pub fn write_tile(&mut self, tile: Tile, stride: u32, values: &[Vec3]) {
        let stride = stride.max(1);
        let blocks = TileGrid::new(tile, stride);
        if tile.x1 > self.width
            || tile.y1 > self.height
            || tile.x0 >= tile.x1
            || tile.y0 >= tile.y1
            || !tile.x0.is_multiple_of(stride)
            || !tile.y0.is_multiple_of(stride)
            || values.len() != blocks.columns as usize * blocks.rows as usize
        {
            return;
        }
        let tw = tile.width() as usize;
        let width = self.width as usize;
        let at = |x: u32, y: u32| y as usize * width + x as usize;
        let mut colors = Vec::with_capacity(tw * tile.height() as usize);
        if stride == 1 {
            for (row, y) in (tile.y0..tile.y1).enumerate() {
                let start = at(tile.x0, y);
                let src = &values[row * tw..(row + 1) * tw];
                self.linear[start..start + tw].copy_from_slice(src);
                colors.extend(src.iter().map(|&c| self.srgb(c)));
            }
        } else {
            colors.resize(tw * tile.height() as usize, Color32::BLACK);
            for (b, &v) in tile_blocks(tile, stride).zip(values) {
                let c = self.srgb(v);
                let (bx0, bx1) = ((b.x0 - tile.x0) as usize, (b.x1 - tile.x0) as usize);
                for y in b.y0..b.y1 {
                    self.linear[at(b.x0, y)..at(b.x1, y)].fill(v);
                    let row = (y - tile.y0) as usize * tw;
                    colors[row + bx0..row + bx1].fill(c);
                }
            }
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
