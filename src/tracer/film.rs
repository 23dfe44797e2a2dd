//! The film: per-pixel accumulation of samples (f64 sums, in sample order, so results are
//! bit-identical whatever the thread count), per-pixel error estimates for adaptive sampling,
//! and the resolve to display values.

use super::tiles::{Tile, anchor_fallback};
use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// One pixel's accumulated samples.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelAccum {
    /// Sum of the finite sample radiances.
    pub sum: DVec3,
    /// Sum of squared sample luminances (for the variance estimate).
    pub sum_lum_sq: f64,
    /// Sum of the luminances of the odd-numbered finite samples (the split-half error
    /// estimate compares their mean with the even-numbered ones').
    pub sum_lum_odd: f64,
    /// Finite samples accumulated.
    pub valid: u32,
    /// Samples taken, finite or not: the index of this pixel's next sample.
    pub taken: u32,
}

pub use crate::math::color::{luminance, srgb_decode, srgb_encode, to_srgb8};

impl PixelAccum {
    #[inline]
    pub fn add(&mut self, l: Vec3) {
        let y = luminance(l) as f64;
        self.sum += l.as_dvec3();
        self.sum_lum_sq += y * y;
        if self.valid % 2 == 1 {
            self.sum_lum_odd += y;
        }
        self.valid += 1;
    }

    #[inline]
    pub fn mean(&self) -> Option<Vec3> {
        (self.valid > 0).then(|| (self.sum / self.valid as f64).as_vec3())
    }

    /// Estimated relative error of the pixel's mean luminance, with a floor on the
    /// denominator so black pixels converge on absolute error (values are in display range,
    /// where 1.0 is white).
    ///
    /// Anti-aliasing samples follow a low-discrepancy sequence, whose means converge much
    /// faster than the i.i.d. standard error `sigma / sqrt(n)` predicts, so that estimate keeps
    /// edge pixels sampling long after they are converged. The estimate used is the split-half
    /// one (Dammertz et al. 2010): half the difference between the means of the even- and
    /// odd-numbered samples, which measures the convergence the sequence actually achieves.
    /// It is floored at `sigma / n` (the best rate a low-discrepancy sequence reaches on a
    /// discontinuity) so a chance agreement of the halves cannot stop a high-variance pixel,
    /// and capped by the i.i.d. estimate, which a periodic sample pattern (halves that differ
    /// forever) would otherwise defeat.
    pub fn relative_error(&self) -> f64 {
        if self.valid < 2 {
            return f64::INFINITY;
        }
        let n = self.valid as f64;
        let sum_lum = 0.2126 * self.sum.x + 0.7152 * self.sum.y + 0.0722 * self.sum.z;
        let mean = sum_lum / n;
        let var = ((self.sum_lum_sq / n - mean * mean) * n / (n - 1.0)).max(0.0);
        let n_odd = (self.valid / 2) as f64;
        let n_even = n - n_odd;
        let split = ((sum_lum - self.sum_lum_odd) / n_even - self.sum_lum_odd / n_odd).abs() * 0.5;
        let sigma = var.sqrt();
        split.max(sigma / n).min(sigma / n.sqrt()) / mean.abs().max(0.1)
    }
}

/// The accumulated image.
#[derive(Clone, Debug)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<PixelAccum>,
}

impl Film {
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            pixels: vec![PixelAccum::default(); width as usize * height as usize],
        }
    }

    /// Empties the film for a `width` x `height` image, reusing its memory: a fresh 1280x720
    /// film is 44 MB whose first touch (page faults) costs more than a coarse preview pass.
    /// Clears in parallel on the current rayon pool.
    pub fn reset(&mut self, width: u32, height: u32) {
        self.reset_grid(width, height, 1);
    }

    /// Like [`Film::reset`], but clears only the pixels whose coordinates are multiples of
    /// `stride` (what a first coarse pass with that block reads and writes); the others are
    /// left stale until [`Film::clear_off_grid`]. Lets the first preview start before the
    /// whole film is cleared.
    pub fn reset_grid(&mut self, width: u32, height: u32, stride: u32) {
        let n = width as usize * height as usize;
        self.width = width;
        self.height = height;
        self.pixels.truncate(n);
        let kept = self.pixels.len();
        self.pixels.resize(n, PixelAccum::default());
        let stride = stride.max(1) as usize;
        let w = (width as usize).max(1);
        self.pixels[..kept]
            .par_chunks_mut(w)
            .enumerate()
            .filter(|(y, _)| y % stride == 0)
            .for_each(|(_, row)| row.iter_mut().step_by(stride).for_each(|p| *p = PixelAccum::default()));
    }

    /// Clears the pixels [`Film::reset_grid`] with `stride` left stale, in parallel.
    pub fn clear_off_grid(&mut self, stride: u32) {
        let stride = stride.max(1) as usize;
        if stride == 1 {
            return;
        }
        let w = (self.width as usize).max(1);
        self.pixels.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            if y % stride != 0 {
                row.fill(PixelAccum::default());
            } else {
                for (x, p) in row.iter_mut().enumerate() {
                    if x % stride != 0 {
                        *p = PixelAccum::default();
                    }
                }
            }
        });
    }

    #[inline]
    pub fn index(&self, x: u32, y: u32) -> usize {
        y as usize * self.width as usize + x as usize
    }

    pub fn pixel(&self, x: u32, y: u32) -> &PixelAccum {
        &self.pixels[self.index(x, y)]
    }

    /// The pixel's mean, or during coarse passes the mean of the nearest already-sampled
    /// anchor ([`anchor_fallback`]).
    pub fn display_value(&self, x: u32, y: u32) -> Vec3 {
        anchor_fallback(x, y, |ax, ay| self.pixel(ax, ay).mean())
    }

    /// Linear display values of every pixel (row-major).
    pub fn linear_image(&self) -> Vec<Vec3> {
        let mut out = Vec::with_capacity(self.pixels.len());
        for y in 0..self.height {
            for x in 0..self.width {
                out.push(self.display_value(x, y));
            }
        }
        out
    }

    /// Mutable views of `tiles`' pixels, in the order of `tiles`, for a pass that writes its
    /// tiles straight into the film in parallel ([`super::render::run_pass`]). The tiles must
    /// lie inside the film and must not overlap (as [`super::tiles::tiles_centre_first`]'s).
    pub fn split_tiles(&mut self, tiles: &[Tile]) -> Vec<FilmTile<'_>> {
        let width = self.width;
        let mut views: Vec<FilmTile<'_>> = tiles
            .iter()
            .map(|&tile| FilmTile {
                tile,
                rows: Vec::with_capacity(tile.height() as usize),
            })
            .collect();
        if width == 0 {
            return views;
        }
        // Tiles by top edge; the ones covering the current row are kept sorted by left edge,
        // so that each row is split left to right once.
        let mut by_top: Vec<usize> = (0..tiles.len()).collect();
        by_top.sort_by_key(|&k| (tiles[k].y0, tiles[k].x0));
        let (mut next, mut active) = (0usize, Vec::<usize>::new());
        for (y, mut row) in self.pixels.chunks_mut(width as usize).enumerate() {
            let y = y as u32;
            active.retain(|&k| tiles[k].y1 > y);
            let before = active.len();
            while next < by_top.len() && tiles[by_top[next]].y0 <= y {
                if tiles[by_top[next]].y1 > y {
                    active.push(by_top[next]);
                }
                next += 1;
            }
            if active.len() != before {
                active.sort_by_key(|&k| tiles[k].x0);
            }
            let mut x = 0;
            for &k in &active {
                let t = tiles[k];
                assert!(
                    t.x0 >= x && t.x1 <= width && t.x0 <= t.x1,
                    "tiles must not overlap or leave the film"
                );
                let rest = std::mem::take(&mut row);
                let (mine, rest) = rest[(t.x0 - x) as usize..].split_at_mut(t.width() as usize);
                views[k].rows.push(mine);
                (row, x) = (rest, t.x1);
            }
        }
        assert!(
            views.iter().all(|v| v.rows.len() == v.tile.height() as usize),
            "tiles must lie inside the film"
        );
        views
    }

    /// Minimum and total samples taken.
    pub fn sample_counts(&self) -> (u32, u64) {
        let min = self.pixels.iter().map(|p| p.taken).min().unwrap_or(0);
        let total = self.pixels.iter().map(|p| p.taken as u64).sum();
        (min, total)
    }
}

/// One tile's pixels, borrowed from the film row by row ([`Film::split_tiles`]).
#[derive(Debug)]
pub struct FilmTile<'a> {
    pub tile: Tile,
    rows: Vec<&'a mut [PixelAccum]>,
}

impl FilmTile<'_> {
    /// Pixel `(x, y)` (image coordinates, inside the tile).
    #[inline]
    pub fn pixel(&self, x: u32, y: u32) -> &PixelAccum {
        &self.rows[(y - self.tile.y0) as usize][(x - self.tile.x0) as usize]
    }

    /// Row `y` of the tile (image coordinates), from its left edge.
    #[inline]
    pub fn row_mut(&mut self, y: u32) -> &mut [PixelAccum] {
        &mut self.rows[(y - self.tile.y0) as usize][..]
    }

    /// Every `stride`-th row of the tile from row `y0`, each from column `x0` on (image
    /// coordinates): a coarse pass's grid rows (empty where `x0` is past the tile).
    pub fn grid_rows(&mut self, x0: u32, y0: u32, stride: u32) -> impl Iterator<Item = &mut [PixelAccum]> {
        let (dx, dy) = ((x0 - self.tile.x0) as usize, (y0 - self.tile.y0) as usize);
        let rows = self.rows.iter_mut().skip(dy).step_by(stride.max(1) as usize);
        rows.map(move |r| r.get_mut(dx..).unwrap_or_default())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trips_and_hits_known_points() {
        assert_eq!(to_srgb8(Vec3::splat(1.0), 1.0), [255; 3]);
        assert_eq!(to_srgb8(Vec3::ZERO, 1.0), [0; 3]);
        // sRGB 128/255 is linear 0.2158605.
        assert_eq!(to_srgb8(Vec3::splat(0.2158605), 1.0)[0], 128);
        for i in 0..=100 {
            let v = i as f32 / 100.0;
            assert!((srgb_decode(srgb_encode(v)) - v).abs() < 1e-5);
        }
    }

    #[test]
    fn coarse_display_fills_from_anchor() {
        let mut f = Film::new(16, 16);
        f.pixels[0].add(Vec3::ONE);
        assert_eq!(f.display_value(7, 7), Vec3::ONE);
        assert_eq!(f.display_value(8, 0), Vec3::ZERO);
    }

    #[test]
    fn reset_clears_and_resizes() {
        let mut f = Film::new(4, 4);
        f.pixels[5].add(Vec3::ONE);
        f.reset(4, 4);
        assert_eq!(f.pixels, Film::new(4, 4).pixels);
        f.pixels[0].add(Vec3::ONE);
        f.reset(6, 3);
        assert_eq!((f.width, f.height), (6, 3));
        assert_eq!(f.pixels, Film::new(6, 3).pixels);
        for p in &mut f.pixels {
            p.add(Vec3::ONE);
        }
        f.reset_grid(6, 3, 2);
        for (i, p) in f.pixels.iter().enumerate() {
            let on_grid = (i % 6) % 2 == 0 && (i / 6) % 2 == 0;
            assert_eq!(*p == PixelAccum::default(), on_grid, "pixel {i}");
        }
        f.clear_off_grid(2);
        assert_eq!(f.pixels, Film::new(6, 3).pixels);
    }

    #[test]
    fn relative_error_shrinks_with_samples() {
        let mut p = PixelAccum::default();
        let mut errs = vec![];
        for i in 0..256 {
            p.add(Vec3::splat(if i % 2 == 0 { 0.2 } else { 0.8 }));
            if i == 15 || i == 255 {
                errs.push(p.relative_error());
            }
        }
        assert!(errs[1] < errs[0] * 0.3);
    }
}
