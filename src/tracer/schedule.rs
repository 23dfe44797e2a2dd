//! The progressive pass schedule shared by the viewer and `glint render`.
//!
//! Coarse passes trace sample 0 of one "anchor" pixel per 8x8, then 4x4, then 2x2 block; the
//! full-resolution pass traces sample 0 of every remaining pixel; sample passes then add
//! samples in doubling batches up to the target. Each pixel's samples are the same (seed,
//! pixel, index) sequence in the same order whichever passes ran, so coarse work is reused
//! and a headless render (which skips the coarse passes) has the same bits.

/// One pass over the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pass {
    /// Sample 0 of pixels whose coordinates are multiples of `block` (and not yet sampled).
    Coarse { block: u32 },
    /// Bring every pixel (that adaptive sampling has not stopped) to `target` samples.
    Samples { target: u32 },
}

impl Pass {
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

/// The whole schedule, with the coarse previews first when `with_previews`.
pub fn schedule(spp: u32, with_previews: bool) -> Vec<Pass> {
    let mut passes = Vec::new();
    if with_previews {
        passes.extend([8, 4, 2].map(|block| Pass::Coarse { block }));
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
}
