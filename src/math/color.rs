//! Colour at the bottom of the stack: the sRGB transfer function both ways (IEC 61966-2-1),
//! the 8-bit decode table, the 8-bit display encoding with exposure, and Rec. 709 luminance.
//! The film, textures, image I/O and the environment map all use these, so an 8-bit value
//! means the same thing everywhere.

use glam::Vec3;
use std::sync::OnceLock;

/// Rec. 709 luminance of linear RGB.
#[inline]
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// sRGB transfer function of a linear value in [0, 1].
#[inline]
pub fn srgb_encode(v: f32) -> f32 {
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// The sRGB transfer function's inverse: an encoded value in [0, 1] to linear.
#[inline]
pub fn srgb_decode(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear values of the 256 sRGB-encoded 8-bit levels.
pub fn srgb8_table() -> &'static [f32; 256] {
    static TABLE: OnceLock<[f32; 256]> = OnceLock::new();
    TABLE.get_or_init(|| std::array::from_fn(|i| srgb_decode(i as f32 / 255.0)))
}

/// A linear radiance scaled by `exposure_scale`, clamped and sRGB-encoded to 8 bits
/// (non-finite channels show black).
#[inline]
pub fn to_srgb8(c: Vec3, exposure_scale: f32) -> [u8; 3] {
    let q = |v: f32| {
        let v = if v.is_finite() {
            (v * exposure_scale).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (srgb_encode(v) * 255.0 + 0.5) as u8
    };
    [q(c.x), q(c.y), q(c.z)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_and_decode_are_inverse_and_meet_at_the_knee() {
        for i in 0..=1000 {
            let v = i as f32 / 1000.0;
            assert!((srgb_decode(srgb_encode(v)) - v).abs() < 2e-6, "{v}");
        }
        // The two branches agree at the knee (continuity).
        assert!((srgb_decode(0.04045) - 0.04045 / 12.92).abs() < 1e-9);
        assert!((srgb_encode(0.003_130_8) - 0.04045).abs() < 1e-4);
    }

    #[test]
    fn eight_bit_levels_round_trip() {
        let table = srgb8_table();
        for (level, &linear) in table.iter().enumerate() {
            assert_eq!(to_srgb8(Vec3::splat(linear), 1.0)[0] as usize, level);
        }
        assert_eq!(to_srgb8(Vec3::new(f32::NAN, 2.0, -1.0), 1.0), [0, 255, 0]);
        assert!((luminance(Vec3::ONE) - 1.0).abs() < 1e-6);
    }
}
