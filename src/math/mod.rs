//! Small numeric building blocks shared by every layer: rays, robust ray offsets, colour,
//! deterministic sample sequences, warps and discrete distributions, optics and microfacets.

pub mod color;
pub mod float;
pub mod microfacet;
pub mod optics;
pub mod ray;
pub mod sampling;
pub mod warp;

pub use ray::Ray;

/// Slices this short are searched by counting, not by bisection.
const SHORT_SEARCH: usize = 16;

/// `items.partition_point(pred)` (`pred` true on a prefix of `items`, false after it), by a
/// branch-free count when `items` is short: a bisection's compare against a random sample
/// is a coin flip, and a mispredicted jump costs more than reading a handful of entries.
#[inline]
pub fn prefix_len<T>(items: &[T], pred: impl Fn(&T) -> bool) -> usize {
    if items.len() <= SHORT_SEARCH {
        items.iter().map(|x| pred(x) as usize).sum()
    } else {
        items.partition_point(pred)
    }
}

#[cfg(test)]
mod tests {
    use super::prefix_len;

    #[test]
    fn prefix_len_is_partition_point_on_short_and_long_slices() {
        for n in [0usize, 1, 2, 3, 15, 16, 17, 40] {
            let v: Vec<f32> = (0..n).map(|i| (i / 2) as f32 * 0.25).collect();
            for k in 0..=4 * n + 2 {
                let u = k as f32 * 0.125 - 0.1;
                assert_eq!(
                    prefix_len(&v, |&c| c <= u),
                    v.partition_point(|&c| c <= u),
                    "n {n} u {u}"
                );
            }
            // A NaN sample compares false with every entry, as in a bisection.
            let nan = f32::from_bits(0x7fc0_0000);
            assert_eq!(prefix_len(&v, |&c| c <= nan), 0);
        }
    }
}
