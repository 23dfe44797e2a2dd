//! Render statistics: ray counts by kind and discarded samples.

use serde::Serialize;

/// Counts of work done, summed over threads (addition commutes, so totals are deterministic).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct RayCounters {
    pub primary: u64,
    pub shadow: u64,
    pub reflection: u64,
    pub refraction: u64,
    /// Path mode: the rays a path continues along after a BSDF sample (a bounce).
    pub bounce: u64,
    /// Samples whose radiance was NaN or infinite; discarded, never accumulated.
    pub nonfinite_samples: u64,
    /// Secondary directions bent back to the correct side of the geometric surface.
    pub wrong_side_fixes: u64,
}

impl RayCounters {
    pub fn add(&mut self, o: &RayCounters) {
        self.primary += o.primary;
        self.shadow += o.shadow;
        self.reflection += o.reflection;
        self.refraction += o.refraction;
        self.bounce += o.bounce;
        self.nonfinite_samples += o.nonfinite_samples;
        self.wrong_side_fixes += o.wrong_side_fixes;
    }

    pub fn total_rays(&self) -> u64 {
        self.primary + self.shadow + self.reflection + self.refraction + self.bounce
    }
}
