//! The statistics panel: rays per second by kind, time to the first image, milliseconds per
//! pass, the share of pixels adaptive sampling has stopped, BVH size and build time, and
//! memory. It only reads what the worker's status events and the built scene already carry;
//! it never changes a render.

use super::app::GlintApp;
use crate::tracer::worker::WorkerStatus;
use crate::tracer::{Pass, RayCounters};
use egui::Ui;

/// Per-generation figures gathered from every status event (the UI keeps only the last one).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderStats {
    pub generation: u64,
    /// Seconds from the generation's start to its first finished pass (the first image).
    pub first_image_s: Option<f64>,
    /// Each finished pass: its label and milliseconds, in schedule order.
    pub passes: Vec<(String, f64)>,
    /// Counters and elapsed seconds at the last status.
    pub counters: RayCounters,
    pub elapsed_s: f64,
}

impl RenderStats {
    /// Folds one status event in; a new generation starts over.
    pub fn observe(&mut self, s: &WorkerStatus) {
        if s.generation != self.generation {
            *self = RenderStats {
                generation: s.generation,
                ..Default::default()
            };
        }
        if self.first_image_s.is_none() {
            self.first_image_s = Some(s.elapsed_s);
        }
        self.passes.push((s.pass.label(), s.last_pass_s * 1e3));
        self.counters = s.counters;
        self.elapsed_s = s.elapsed_s;
    }

    /// Rays per second of each kind (primary, shadow, reflection, refraction) over the
    /// generation so far.
    pub fn rays_per_s(&self) -> [(&'static str, f64); 4] {
        let t = self.elapsed_s.max(1e-9);
        let c = &self.counters;
        [
            ("primary", c.primary as f64 / t),
            ("shadow", c.shadow as f64 / t),
            ("reflection", c.reflection as f64 / t),
            ("refraction", c.refraction as f64 / t),
        ]
    }
}

/// Rays per second in readable units.
pub fn rate(r: f64) -> String {
    if r >= 1e6 {
        format!("{:.2} M/s", r / 1e6)
    } else if r >= 1e3 {
        format!("{:.1} k/s", r / 1e3)
    } else {
        format!("{r:.0} /s")
    }
}

/// Bytes in readable units.
pub fn bytes(b: usize) -> String {
    let b = b as f64;
    if b >= 1024.0 * 1024.0 {
        format!("{:.1} MiB", b / (1024.0 * 1024.0))
    } else if b >= 1024.0 {
        format!("{:.1} KiB", b / 1024.0)
    } else {
        format!("{b} B")
    }
}

impl GlintApp {
    /// The Statistics section.
    pub(super) fn stats_ui(&mut self, ui: &mut Ui) {
        let st = &self.render.render_stats;
        egui::Grid::new("glint-stats")
            .num_columns(2)
            .striped(true)
            .show(ui, |ui| {
                for (kind, r) in st.rays_per_s() {
                    ui.label(format!("{kind} rays"));
                    ui.label(rate(r));
                    ui.end_row();
                }
                let total: f64 = st.rays_per_s().iter().map(|(_, r)| r).sum();
                ui.label("all rays");
                ui.label(rate(total));
                ui.end_row();
                ui.label("first image");
                ui.label(st.first_image_s.map_or("—".into(), |s| format!("{:.1} ms", s * 1e3)));
                ui.end_row();
                ui.label("last pass");
                ui.label(
                    st.passes
                        .last()
                        .map_or("—".into(), |(name, ms)| format!("{ms:.1} ms ({name})")),
                );
                ui.end_row();
                if let Some(s) = &self.render.status {
                    ui.label("pixels stopped early");
                    ui.label(converged_text(s, self.render.scene.as_deref()));
                    ui.end_row();
                }
                if let Some(scene) = &self.render.scene {
                    let g = &scene.geometry;
                    ui.label("triangles");
                    ui.label(g.triangle_count().to_string());
                    ui.end_row();
                    ui.label(format!("BVH nodes ({}-wide)", crate::accel::bvh::WIDTH));
                    ui.label(g.bvh_node_count().to_string());
                    ui.end_row();
                    ui.label("geometry + BVH build");
                    ui.label(format!("{:.1} ms", g.build_seconds * 1e3));
                    ui.end_row();
                    ui.label("geometry + BVH memory");
                    ui.label(bytes(g.memory_bytes()));
                    ui.end_row();
                }
                ui.label("image buffers");
                // The linear copy (12 bytes a pixel) and the RGBA8 texture (4).
                ui.label(bytes(self.render.image.linear.len() * 16));
                ui.end_row();
            });
        if st.passes.len() > 1 {
            egui::CollapsingHeader::new("ms per pass")
                .id_salt("glint-stats-passes")
                .show(ui, |ui| {
                    for (name, ms) in &st.passes {
                        ui.label(format!("{name}: {ms:.1} ms"));
                    }
                });
        }
    }
}

/// The share of pixels adaptive sampling stopped before the pass target.
fn converged_text(s: &WorkerStatus, scene: Option<&crate::scene::Scene>) -> String {
    let adaptive = scene.is_some_and(|sc| sc.settings.adaptive_threshold > 0.0);
    match (adaptive, s.pass) {
        (false, _) => "adaptive sampling off".into(),
        (true, Pass::Coarse { .. }) => "— (previews)".into(),
        (true, Pass::Samples { .. }) => match s.pixels_stopped {
            Some((stopped, total)) if total > 0 => {
                format!("{:.1}% ({stopped} of {total})", 100.0 * stopped as f64 / total as f64)
            }
            _ => "—".into(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(generation: u64, pass: Pass, elapsed_s: f64, primary: u64) -> WorkerStatus {
        WorkerStatus {
            generation,
            pass,
            pass_index: 0,
            pass_count: 3,
            spp_reached: 0,
            spp_target: 4,
            elapsed_s,
            last_pass_s: 0.01,
            mrays_per_s: 0.0,
            counters: RayCounters {
                primary,
                ..Default::default()
            },
            pixels_stopped: None,
            converged: false,
        }
    }

    #[test]
    fn a_generation_keeps_its_first_image_time_and_a_new_one_starts_over() {
        let mut st = RenderStats::default();
        st.observe(&status(3, Pass::Coarse { block: 8 }, 0.02, 100));
        st.observe(&status(3, Pass::Samples { target: 1 }, 0.5, 1100));
        assert_eq!(st.first_image_s, Some(0.02));
        assert_eq!(st.passes.len(), 2);
        assert!((st.rays_per_s()[0].1 - 2200.0).abs() < 1e-9);
        st.observe(&status(4, Pass::Coarse { block: 8 }, 0.03, 10));
        assert_eq!((st.generation, st.first_image_s, st.passes.len()), (4, Some(0.03), 1));
    }

    #[test]
    fn units() {
        assert_eq!(rate(2.5e6), "2.50 M/s");
        assert_eq!(rate(1500.0), "1.5 k/s");
        assert_eq!(bytes(3 * 1024 * 1024), "3.0 MiB");
        assert_eq!(bytes(100), "100 B");
    }
}
