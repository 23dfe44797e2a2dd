//! The progressive pass schedule shared by the viewer and `glint render`.
//!
//! Coarse passes trace sample 0 of one "anchor" pixel per 16x16, then 8x8, 4x4 and 2x2 block
//! (the 1/16 pass is a quarter of the 1/8 pass's work, which is what puts the first image of an
//! edit within a 60 Hz frame); the full-resolution pass traces sample 0 of every remaining pixel; sample passes then add
//! samples in doubling batches up to the target. Each pixel's samples are the same (seed,
//! pixel, index) sequence in the same order whichever passes ran, so coarse work is reused
//! and a headless render (which skips the coarse passes) has the same bits.

/// The coarse previews' blocks, coarsest first (anchors and their fallback:
/// [`super::tiles`]).
pub const COARSE_BLOCKS: [u32; 4] = [16, 8, 4, 2];

/// One pass over the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pass {
    /// Sample 0 of pixels whose coordinates are multiples of `block` (and not yet sampled).
    Coarse { block: u32 },
    /// Bring every pixel (that adaptive sampling has not stopped) to `target` samples.
    Samples { target: u32 },
}

impl Pass {
    /// The spacing of the pixels the pass visits: its block for a coarse pass, 1 otherwise.
    pub fn stride(&self) -> u32 {
        match self {
            Pass::Coarse { block } => (*block).max(1),
            Pass::Samples { .. } => 1,
        }
    }

    pub fn label(&self) -> String {
        match self {
            Pass::Coarse { block } => format!("preview 1/{block}"),
            Pass::Samples { target: 1 } => "full resolution".into(),
            Pass::Samples { target } => format!("{target} spp"),
        }
    }
}

/// The sample-pass targets for `spp`: 1, 2, 4, ... doubling, ending exactly at `spp`.
pub fn sample_targets(spp: u32) -> Vec<u32> {
    let mut out = Vec::new();
    let mut t = 1u32;
    while t < spp {
        out.push(t);
        t = t.saturating_mul(2);
    }
    out.push(spp.max(1));
    out
}

/// Whether the previews after the first are worth running, given how many of the first
/// preview's `anchors` the re-shading cache answered from `kept` values (no ray, no shading).
///
/// Finer previews show an edit refining while full resolution is far off. When the cache
/// keeps all but an eighth of the values (a light colour or intensity edit keeps every one, a
/// material edit all but the pixels that see the material), full resolution is a pass over
/// memory plus that eighth re-shaded, a few frames away, and each finer preview would only
/// repeat part of that pass over memory: the 1/2 preview reads half of the image's cache
/// lines for a quarter of its pixels. The decision reads the cache's answers, not a clock,
/// so the same edit always runs the same passes (and every pass order gives the same bits).
pub fn finer_previews_pay(anchors: u64, kept: u64) -> bool {
    let rendered = anchors.saturating_sub(kept);
    rendered.saturating_mul(8) > anchors
}

/// The whole schedule, with the coarse previews first when `with_previews`.
pub fn schedule(spp: u32, with_previews: bool) -> Vec<Pass> {
    let mut passes = Vec::new();
    if with_previews {
        passes.extend(COARSE_BLOCKS.map(|block| Pass::Coarse { block }));
    }
    passes.extend(sample_targets(spp).into_iter().map(|target| Pass::Samples { target }));
    passes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_double_and_end_at_spp() {
        assert_eq!(sample_targets(1), vec![1]);
        assert_eq!(sample_targets(16), vec![1, 2, 4, 8, 16]);
        assert_eq!(sample_targets(10), vec![1, 2, 4, 8, 10]);
    }

    #[test]
    fn finer_previews_pay_unless_nearly_every_value_is_kept() {
        assert!(finer_previews_pay(3600, 0), "a camera move keeps nothing");
        assert!(finer_previews_pay(3600, 3000), "a sixth rendered");
        assert!(!finer_previews_pay(3600, 3150), "an eighth rendered");
        assert!(!finer_previews_pay(3600, 3600), "a light colour edit keeps everything");
        assert!(!finer_previews_pay(0, 0), "nothing to preview");
    }

    #[test]
    fn previews_come_first_coarsest_first() {
        let coarse = |block| Pass::Coarse { block };
        assert_eq!(
            schedule(2, true),
            vec![
                coarse(16),
                coarse(8),
                coarse(4),
                coarse(2),
                Pass::Samples { target: 1 },
                Pass::Samples { target: 2 }
            ]
        );
        assert_eq!(
            schedule(2, false),
            vec![Pass::Samples { target: 1 }, Pass::Samples { target: 2 }]
        );
    }
}
