//! The viewport image: the linear display values streamed by the worker (coarse previews at
//! anchor resolution, expanded here), resolved to sRGB at the current exposure and uploaded
//! tile by tile with `TextureHandle::set_partial`. Exposure changes re-resolve the stored
//! linear image; they never re-trace.

use crate::math::color::to_srgb8;
use crate::tracer::tiles::{Tile, TileGrid, tile_blocks};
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracer::tiles::{anchor_of, expand_tile, tiles_centre_first};

    fn view(ctx: &egui::Context, w: u32, h: u32) -> ImageView {
        let mut v = ImageView::new();
        v.ensure_size(ctx, w, h);
        v
    }

    /// Values with a different colour in every block, bright enough to leave the sRGB range.
    fn values(tile: Tile, stride: u32) -> Vec<Vec3> {
        tile_blocks(tile, stride)
            .map(|b| Vec3::new(b.x0 as f32 / 40.0, b.y0 as f32 / 24.0, 0.3 + stride as f32 * 0.1))
            .collect()
    }

    /// A coarse tile at anchor resolution shows exactly what the same tile expanded to one
    /// value per pixel shows, clipped edge tiles included.
    #[test]
    fn coarse_tiles_expand_to_the_per_pixel_image() {
        let ctx = egui::Context::default();
        let (w, h) = (72, 40);
        for stride in [16, 8, 4, 2] {
            let (mut coarse, mut full) = (view(&ctx, w, h), view(&ctx, w, h));
            for tile in tiles_centre_first(w, h, 32) {
                let v = values(tile, stride);
                coarse.write_tile(tile, stride, &v);
                full.write_tile(tile, 1, &expand_tile(tile, stride, &v));
            }
            assert_eq!(coarse.linear, full.linear, "stride {stride}");
            assert!(coarse.linear.iter().all(|c| c.z > 0.0), "every pixel written");
            for (x, y) in [(0, 0), (17, 9), (71, 39), (40, 31)] {
                assert_eq!(coarse.shown_color(x, y), full.shown_color(x, y));
                let (ax, ay) = anchor_of(x, y, stride);
                assert_eq!(
                    coarse.linear[(y * w + x) as usize],
                    coarse.linear[(ay * w + ax) as usize]
                );
            }
            assert_eq!(coarse.tiles_uploaded, full.tiles_uploaded);
        }
    }

    #[test]
    fn malformed_tiles_are_ignored() {
        let ctx = egui::Context::default();
        let mut v = view(&ctx, 64, 32);
        let tile = Tile {
            x0: 8,
            y0: 0,
            x1: 40,
            y1: 32,
        };
        // One value short, misaligned to the stride, outside the image.
        v.write_tile(tile, 8, &values(tile, 8)[1..]);
        v.write_tile(tile, 16, &values(tile, 16));
        let outside = Tile { x1: 72, ..tile };
        v.write_tile(outside, 8, &values(outside, 8));
        assert_eq!(v.tiles_uploaded, 0);
        assert!(v.linear.iter().all(|c| *c == Vec3::ZERO));
        v.write_tile(tile, 8, &values(tile, 8));
        assert_eq!(v.tiles_uploaded, 1);
    }
}
