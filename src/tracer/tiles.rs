//! Tiles and coarse previews: the one home of the block / anchor idea that the film, the
//! render passes, the worker and the viewer's image share.
//!
//! An image is cut into square tiles ([`tiles_centre_first`]), each a parallel job. A coarse
//! preview with block `b` traces one *anchor* pixel per `b x b` block (the pixel whose
//! coordinates are multiples of `b`, [`TileGrid`]); until a pixel has its own sample it shows
//! the value of the nearest sampled anchor of its 2x2, 4x4 or 8x8 block ([`anchor_fallback`]).
//! Tiles are aligned to [`ANCHOR_ALIGN`] pixels, so every anchor a pixel falls back to lies in
//! the pixel's own tile, and a coarse tile event can carry one value per block
//! ([`tile_blocks`], [`expand_tile`]).

use glam::Vec3;

/// A rectangle of pixels `[x0, x1) x [y0, y1)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tile {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl Tile {
    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }
    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }
    pub fn pixel_count(&self) -> u64 {
        self.width() as u64 * self.height() as u64
    }
}

/// Tiles covering the image, sorted centre-first (what a viewer wants to see first), ties
/// broken by position so the order is fixed.
pub fn tiles_centre_first(width: u32, height: u32, size: u32) -> Vec<Tile> {
    let size = size.max(1);
    let mut tiles = Vec::new();
    for y0 in (0..height).step_by(size as usize) {
        for x0 in (0..width).step_by(size as usize) {
            tiles.push(Tile {
                x0,
                y0,
                x1: (x0 + size).min(width),
                y1: (y0 + size).min(height),
            });
        }
    }
    let (cx, cy) = (width as f32 * 0.5, height as f32 * 0.5);
    let dist = |t: &Tile| {
        let dx = (t.x0 + t.x1) as f32 * 0.5 - cx;
        let dy = (t.y0 + t.y1) as f32 * 0.5 - cy;
        dx * dx + dy * dy
    };
    tiles.sort_by(|a, b| dist(a).total_cmp(&dist(b)).then((a.y0, a.x0).cmp(&(b.y0, b.x0))));
    tiles
}

/// The grid of a tile's pixels whose coordinates are multiples of `stride`: the first column
/// and row, and the number of columns and rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileGrid {
    pub x0: u32,
    pub y0: u32,
    pub columns: u32,
    pub rows: u32,
    pub stride: u32,
}

impl TileGrid {
    pub fn new(tile: Tile, stride: u32) -> Self {
        let stride = stride.max(1);
        let x0 = tile.x0.next_multiple_of(stride);
        let y0 = tile.y0.next_multiple_of(stride);
        let count = |first: u32, end: u32| if first < end { (end - first).div_ceil(stride) } else { 0 };
        Self {
            x0,
            y0,
            columns: count(x0, tile.x1),
            rows: count(y0, tile.y1),
            stride,
        }
    }

    /// Index into a [`TileResult`](super::render::TileResult)'s `pixels` of pixel `(x, y)`, if it lies on the grid.
    #[inline]
    pub fn index(&self, x: u32, y: u32) -> Option<usize> {
        if x < self.x0
            || y < self.y0
            || !(x - self.x0).is_multiple_of(self.stride)
            || !(y - self.y0).is_multiple_of(self.stride)
        {
            return None;
        }
        let (i, j) = ((x - self.x0) / self.stride, (y - self.y0) / self.stride);
        (i < self.columns && j < self.rows).then_some(j as usize * self.columns as usize + i as usize)
    }
}

/// The blocks a pixel's display value falls back through, finest first: its own sample, then
/// the anchors of its 2x2, 4x4 and 8x8 blocks. The 1/16 preview is shown from its anchors
/// alone (the worker streams one value per anchor), and every 16-anchor is also an 8-anchor.
pub const FALLBACK_BLOCKS: [u32; 4] = [1, 2, 4, 8];

/// Tiles whose display values fall back to anchors are aligned to this many pixels (the
/// largest fallback block), so every anchor a pixel reads lies in its own tile.
pub const ANCHOR_ALIGN: u32 = 8;

/// Coarse passes use tiles this many times the job's tile size on a side: they trace few
/// pixels per tile, and larger tiles mean 16x fewer tile events (15 instead of 240 at
/// 1280x720 with 64-pixel tiles) for the same image. With [`ANCHOR_ALIGN`]-aligned tiles they
/// are multiples of 32 pixels, so each starts on an anchor of every preview block (16 at most)
/// and a coarse tile event is exactly its anchors' values.
pub const COARSE_TILE_FACTOR: u32 = 4;

/// The anchor of pixel `(x, y)` for `block` (a power of two): the block's top-left pixel.
#[inline]
pub fn anchor_of(x: u32, y: u32, block: u32) -> (u32, u32) {
    (x & !(block - 1), y & !(block - 1))
}

/// The value pixel `(x, y)` shows: `mean` of the first of [`FALLBACK_BLOCKS`]' anchors that has
/// a sample (its own pixel first), black if none has yet.
#[inline]
pub fn anchor_fallback(x: u32, y: u32, mean: impl Fn(u32, u32) -> Option<Vec3>) -> Vec3 {
    for block in FALLBACK_BLOCKS {
        let (ax, ay) = anchor_of(x, y, block);
        if let Some(m) = mean(ax, ay) {
            return m;
        }
    }
    Vec3::ZERO
}

/// `tile_size` rounded up to [`ANCHOR_ALIGN`]: the tile size of a progressive job whose
/// previews fall back to anchors.
pub fn aligned_tile_size(tile_size: u32) -> u32 {
    tile_size.max(ANCHOR_ALIGN).next_multiple_of(ANCHOR_ALIGN)
}

/// The blocks of a tile event with this `stride`, in the order of its values: `stride`-pixel
/// squares from the tile's corner, row-major, clipped at the tile's right and bottom edges.
pub fn tile_blocks(tile: Tile, stride: u32) -> impl Iterator<Item = Tile> {
    let b = stride.max(1);
    let g = TileGrid::new(tile, b);
    (0..g.rows).flat_map(move |j| {
        (0..g.columns).map(move |i| {
            let (x0, y0) = (g.x0 + i * b, g.y0 + j * b);
            Tile {
                x0,
                y0,
                x1: (x0 + b).min(tile.x1),
                y1: (y0 + b).min(tile.y1),
            }
        })
    })
}

/// A tile event's values expanded to one per pixel, row-major within `tile`: what the viewer
/// shows. Values missing from a malformed event are black.
pub fn expand_tile(tile: Tile, stride: u32, values: &[Vec3]) -> Vec<Vec3> {
    if stride <= 1 {
        return values.to_vec();
    }
    let tw = tile.width() as usize;
    let mut out = vec![Vec3::ZERO; tw * tile.height() as usize];
    for (block, &v) in tile_blocks(tile, stride).zip(values) {
        for y in block.y0..block.y1 {
            let row = (y - tile.y0) as usize * tw;
            out[row + (block.x0 - tile.x0) as usize..row + (block.x1 - tile.x0) as usize].fill(v);
        }
    }
    out
}

/// `tile_size`, halved (down to 8) until a `width x height` image has at least four tiles per
/// thread: a small image in one tile would keep every thread but one idle. Tiles only
/// schedule work; the image is the same for any tile size.
pub fn tile_size_for(width: u32, height: u32, tile_size: u32, threads: usize) -> u32 {
    let mut size = tile_size.max(1);
    let tiles = |s: u32| width.div_ceil(s) as usize * height.div_ceil(s) as usize;
    while size > 8 && tiles(size) < 4 * threads {
        size /= 2;
    }
    size
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_images_get_enough_tiles_for_every_thread() {
        // 64x64 on 2 threads: one 64-pixel tile would idle a thread; 16 gives 16 tiles.
        assert_eq!(tile_size_for(64, 64, 64, 2), 16);
        assert_eq!(tile_size_for(1280, 720, 64, 2), 64);
        assert_eq!(tile_size_for(4, 4, 64, 16), 8, "never below 8");
        assert_eq!(tile_size_for(640, 480, 32, 0), 32);
    }
}
