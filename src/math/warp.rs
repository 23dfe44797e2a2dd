//! Warps from the unit square to directions and points, with their densities, and the
//! discrete distributions that pick lights and environment-map cells: what the path
//! integrator and the emitters sample with. Every warp takes its random numbers as
//! arguments, so samples stay a function of (seed, pixel, sample index, dimension).

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, FRAC_PI_2, FRAC_PI_4, TAU};

/// Shirley-Chiu's concentric map of the square onto the unit disk: area-preserving, with
/// little distortion, so stratified squares stay stratified on the disk.
#[inline]
pub fn square_to_disk_concentric(u: (f32, f32)) -> Vec2 {
    let (x, y) = (2.0 * u.0 - 1.0, 2.0 * u.1 - 1.0);
    if x == 0.0 && y == 0.0 {
        return Vec2::ZERO;
    }
    let (r, theta) = if x.abs() > y.abs() {
        (x, FRAC_PI_4 * (y / x))
    } else {
        (y, FRAC_PI_2 - FRAC_PI_4 * (x / y))
    };
    Vec2::new(r * theta.cos(), r * theta.sin())
}

/// A cosine-distributed direction about +z (Malley's method).
#[inline]
pub fn square_to_cosine_hemisphere(u: (f32, f32)) -> Vec3 {
    let d = square_to_disk_concentric(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// The density of [`square_to_cosine_hemisphere`] in solid angle: `cos(theta) / pi`.
#[inline]
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) * FRAC_1_PI
}

/// A uniformly distributed direction on the unit sphere.
#[inline]
pub fn square_to_uniform_sphere(u: (f32, f32)) -> Vec3 {
    let z = 1.0 - 2.0 * u.0;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = TAU * u.1;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// The density of [`square_to_uniform_sphere`]: `1 / (4 pi)`.
pub const UNIFORM_SPHERE_PDF: f32 = 0.25 * FRAC_1_PI;

/// Uniform barycentrics of a point on a triangle (`b0`, `b1`; `b2 = 1 - b0 - b1`).
#[inline]
pub fn square_to_triangle(u: (f32, f32)) -> (f32, f32) {
    let su = u.0.sqrt();
    (1.0 - su, u.1 * su)
}

/// The power heuristic (beta = 2) weight of a technique with density `a` against one with
/// density `b` (Veach 1997): `a^2 / (a^2 + b^2)`, 0 when both are 0.
#[inline]
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2.is_infinite() {
        return 1.0;
    }
    if a2 + b2 > 0.0 { a2 / (a2 + b2) } else { 0.0 }
}

/// A right-handed orthonormal frame around a unit normal: local `z` is `n`.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    pub s: Vec3,
    pub t: Vec3,
    pub n: Vec3,
}

impl Frame {
    #[inline]
    pub fn new(n: Vec3) -> Self {
        let (s, t) = n.any_orthonormal_pair();
        Self { s, t, n }
    }

    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

/// A piecewise-constant distribution over `n` bins (pbrt's `PiecewiseConstant1D` over
/// [0, 1)), sampled by inverting its CDF.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Distribution1D {
    /// Bin weights, non-negative.
    weights: Vec<f32>,
    /// `cdf[i]` is the total of bins `0..i` over the sum (length `n + 1`, ends at 1).
    cdf: Vec<f32>,
    /// Each bin's weight over the sum (0 when the sum is), kept so a sample divides by nothing.
    probability: Vec<f32>,
    sum: f64,
}

impl Distribution1D {
    /// A distribution proportional to `weights` (non-finite or negative ones count as 0).
    pub fn new(weights: Vec<f32>) -> Self {
        let weights: Vec<f32> = weights
            .into_iter()
            .map(|w| if w.is_finite() && w > 0.0 { w } else { 0.0 })
            .collect();
        let mut cdf = Vec::with_capacity(weights.len() + 1);
        cdf.push(0.0f32);
        // Summed in f64: a million emissive triangles would lose the small ones in f32.
        let mut acc = 0.0f64;
        let mut partial = Vec::with_capacity(weights.len());
        for &w in &weights {
            acc += w as f64;
            partial.push(acc);
        }
        let sum = acc;
        for p in partial {
            cdf.push(if sum > 0.0 { (p / sum) as f32 } else { 0.0 });
        }
        if let Some(last) = cdf.last_mut()
            && sum > 0.0
        {
            *last = 1.0;
        }
        let probability = weights
            .iter()
            .map(|&w| if sum > 0.0 { (w as f64 / sum) as f32 } else { 0.0 })
            .collect();
        Self {
            weights,
            cdf,
            probability,
            sum,
        }
    }

    /// The number of bins.
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }

    /// The sum of the weights.
    pub fn sum(&self) -> f64 {
        self.sum
    }

    /// Whether any bin can be sampled.
    pub fn is_sampleable(&self) -> bool {
        self.sum > 0.0
    }

    /// The probability of bin `i`.
    #[inline]
    pub fn probability(&self, i: usize) -> f32 {
        self.probability.get(i).copied().unwrap_or(0.0)
    }

    /// The bin `u` in [0, 1) falls in (never a zero-weight bin), its probability, and `u`
    /// remapped to [0, 1) within the bin (so one number picks a bin and a point in it).
    /// None when every weight is zero.
    #[inline]
    pub fn sample(&self, u: f32) -> Option<(usize, f32, f32)> {
        if !self.is_sampleable() {
            return None;
        }
        // The last cdf entry <= u, skipping empty bins (their cdf entries are equal).
        let i = super::prefix_len(&self.cdf, |&c| c <= u)
            .saturating_sub(1)
            .min(self.len() - 1);
        let i = self.first_nonzero_from(i)?;
        let (lo, hi) = (self.cdf[i], self.cdf[i + 1]);
        let remapped = if hi > lo {
            ((u - lo) / (hi - lo)).clamp(0.0, ONE_MINUS_EPSILON)
        } else {
            0.5
        };
        Some((i, self.probability(i), remapped))
    }

    /// `i`, or the nearest bin with weight at or after it (before it at the end): rounding
    /// in the cdf can land `u` on an empty bin's edge.
    fn first_nonzero_from(&self, i: usize) -> Option<usize> {
        (i..self.len())
            .find(|&k| self.weights[k] > 0.0)
            .or_else(|| (0..i).rev().find(|&k| self.weights[k] > 0.0))
    }
}

/// The largest f32 below 1: sample values stay in [0, 1).
pub const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// `1 - cos(theta_max)` of the cone a sphere of `radius` subtends from a point at squared
/// distance `dc2` from its centre, without cancellation for small spheres; None inside the
/// sphere.
#[inline]
fn one_minus_cos_max(dc2: f32, radius: f32) -> Option<f32> {
    if !dc2.is_finite() || dc2 <= radius * radius {
        return None;
    }
    let sin2_max = radius * radius / dc2;
    let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
    Some(sin2_max / (1.0 + cos_max))
}

/// A direction drawn uniformly in the cone a sphere subtends (pbrt-v4 section 6.2.3).
#[derive(Clone, Copy, Debug)]
pub struct ConeSample {
    pub wi: Vec3,
    /// Distance to the sphere's near side along `wi`.
    pub distance: f32,
    /// `1 - cos(theta_max)` of the cone (its solid angle over 2 pi).
    pub one_minus_cos_max: f32,
}

impl ConeSample {
    /// The solid-angle density of the direction: one over the cone's solid angle.
    #[inline]
    pub fn pdf(&self) -> f32 {
        1.0 / (TAU * self.one_minus_cos_max)
    }
}

/// The solid-angle density of [`sample_sphere_cone`] from `p` (0 inside the sphere).
#[inline]
pub fn sphere_cone_pdf(p: Vec3, center: Vec3, radius: f32) -> f32 {
    match one_minus_cos_max((center - p).length_squared(), radius) {
        Some(om) if om > 0.0 => 1.0 / (TAU * om),
        _ => 0.0,
    }
}

/// A direction uniformly distributed in the cone the sphere (`center`, `radius`) subtends
/// from `p`; None inside the sphere or when the cone is too thin to have a solid angle.
#[inline]
pub fn sample_sphere_cone(p: Vec3, center: Vec3, radius: f32, u: (f32, f32)) -> Option<ConeSample> {
    let wc = center - p;
    let dc2 = wc.length_squared();
    let om_max = one_minus_cos_max(dc2, radius)?;
    if om_max <= 0.0 {
        return None;
    }
    let dc = dc2.sqrt();
    let w = wc / dc;
    let om = u.0 * om_max;
    let cos_t = 1.0 - om;
    let sin_t = (om * (2.0 - om)).max(0.0).sqrt();
    let phi = TAU * u.1;
    let (t1, t2) = w.any_orthonormal_pair();
    let wi = (sin_t * phi.cos() * t1 + sin_t * phi.sin() * t2 + cos_t * w).normalize();
    let distance = (dc * cos_t - (radius * radius - dc2 * sin_t * sin_t).max(0.0).sqrt()).max(0.0);
    Some(ConeSample {
        wi,
        distance,
        one_minus_cos_max: om_max,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn concentric_disk_and_hemisphere_stay_inside() {
        for i in 0..64 {
            for j in 0..64 {
                let u = ((i as f32 + 0.5) / 64.0, (j as f32 + 0.5) / 64.0);
                assert!(square_to_disk_concentric(u).length() <= 1.0 + 1e-6);
                let w = square_to_cosine_hemisphere(u);
                assert!((w.length() - 1.0).abs() < 1e-5 && w.z >= 0.0);
                assert!((square_to_uniform_sphere(u).length() - 1.0).abs() < 1e-5);
            }
        }
    }

    /// The cosine warp's mean of cos(theta) is 2/3 (the first moment of cos/pi over the
    /// hemisphere), and the uniform sphere's mean z is 0.
    #[test]
    fn warps_have_their_stated_moments() {
        let n = 256;
        let (mut cos_mean, mut z_mean) = (0.0f64, 0.0f64);
        for i in 0..n {
            for j in 0..n {
                let u = ((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                cos_mean += square_to_cosine_hemisphere(u).z as f64;
                z_mean += square_to_uniform_sphere(u).z as f64;
            }
        }
        let count = (n * n) as f64;
        // Midpoint quadrature on a 256 x 256 grid: about 1e-4 of error is the grid's.
        assert!((cos_mean / count - 2.0 / 3.0).abs() < 3e-4, "{}", cos_mean / count);
        assert!((z_mean / count).abs() < 1e-4);
    }

    #[test]
    fn distribution_picks_bins_by_weight_and_skips_empty_ones() {
        let d = Distribution1D::new(vec![1.0, 0.0, 3.0, 0.0]);
        assert_eq!(d.probability(0), 0.25);
        assert_eq!(d.probability(1), 0.0);
        let mut counts = [0usize; 4];
        for k in 0..4000 {
            let (i, p, r) = d.sample((k as f32 + 0.5) / 4000.0).expect("sampleable");
            assert!((0.0..1.0).contains(&r));
            assert_eq!(p, d.probability(i));
            counts[i] += 1;
        }
        assert_eq!(counts, [1000, 0, 3000, 0]);
        assert_eq!(d.sample(0.25).map(|s| s.0), Some(2));
        assert!(Distribution1D::new(vec![0.0, f32::NAN, -1.0]).sample(0.5).is_none());
    }

    #[test]
    fn power_heuristic_weights_sum_to_one() {
        for (a, b) in [(1.0f32, 2.0f32), (0.3, 0.0), (5.0, 5.0)] {
            assert!((power_heuristic(a, b) + power_heuristic(b, a) - 1.0).abs() < 1e-6);
        }
        assert_eq!(power_heuristic(f32::INFINITY, 3.0), 1.0);
        assert_eq!(power_heuristic(0.0, 0.0), 0.0);
    }
}
