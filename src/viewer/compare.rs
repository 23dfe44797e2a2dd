//! A/B comparison in the viewport: a snapshot "A" of the image shown beside the live image
//! by a draggable split, and a difference heat map (with RMSE, relMSE, PSNR) of the live image
//! against A or against a loaded PNG/EXR reference, updated as the image refines. All of it is
//! display only: nothing here starts or restarts a render. The metrics are
//! [`crate::compare`]'s.

use super::app::GlintApp;
use crate::compare::{self, Image, Metrics};
use crate::math::color::to_srgb8;
use egui::{Color32, ColorImage, Pos2, Rect, Sense, Stroke, TextureHandle, TextureOptions, Ui, Vec2};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// The heat map and metrics are recomputed at most this often while tiles stream in.
const REFRESH: Duration = Duration::from_millis(150);

/// What the viewport shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum CompareMode {
    /// The live image only.
    #[default]
    Off,
    /// Snapshot A left of the divider, the live image right of it.
    Split,
    /// The heat map of |live - A|.
    DiffSnapshot,
    /// The heat map of |live - reference|.
    DiffReference,
}

/// Which side of the split a viewport column shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    A,
    Live,
}

/// The comparison state (a viewer setting, never saved in the scene).
pub struct CompareState {
    pub mode: CompareMode,
    /// The divider's position as a fraction of the image width, in [0, 1]: columns left of
    /// it show A.
    pub split: f32,
    /// The linear image captured by "Snapshot A" (exposure not applied).
    pub snapshot: Option<Image>,
    /// The loaded reference (as read: linear, and 8-bit for a PNG) and its file.
    pub reference: Option<(PathBuf, Image)>,
    /// The live image against the current target, or why it cannot be compared.
    pub metrics: Option<Result<Metrics, String>>,
    /// Difference luminance at the top of the heat map's ramp, as last drawn.
    pub heat_scale: f32,
    /// Whether the heat map's scale follows the image ([`compare::auto_scale`], the 99th
    /// percentile) or is `heat_scale_manual`.
    pub heat_scale_auto: bool,
    /// The fixed full-ramp difference luminance when not automatic (default 0.1).
    pub heat_scale_manual: f32,
    /// Times the metrics were recomputed (for tests).
    pub updates: u64,
    snapshot_texture: Option<(f32, TextureHandle)>,
    diff_texture: Option<TextureHandle>,
    /// What the metrics were computed from: (mode, tiles uploaded, exposure), and when.
    computed: Option<(CompareMode, u64, f32, u64)>,
    computed_at: Option<Instant>,
    /// Bumped when A or the reference changes, so the metrics are redone.
    inputs: u64,
}

impl Default for CompareState {
    fn default() -> Self {
        Self {
            mode: CompareMode::Off,
            split: 0.5,
            snapshot: None,
            reference: None,
            metrics: None,
            heat_scale: 0.0,
            heat_scale_auto: true,
            heat_scale_manual: 0.1,
            updates: 0,
            snapshot_texture: None,
            diff_texture: None,
            computed: None,
            computed_at: None,
            inputs: 0,
        }
    }
}

impl CompareState {
    /// The side of the split shown at image column `x` (pixels) of an image `width` wide.
    pub fn side_at(&self, x: f32, width: f32) -> Side {
        if x < self.split.clamp(0.0, 1.0) * width {
            Side::A
        } else {
            Side::Live
        }
    }

    /// The target the heat map and metrics compare the live image against, if any.
    fn target(&self) -> Option<&Image> {
        match self.mode {
            CompareMode::DiffSnapshot | CompareMode::Split => self.snapshot.as_ref(),
            CompareMode::DiffReference => self.reference.as_ref().map(|(_, r)| r),
            CompareMode::Off => None,
        }
    }
}

fn srgb_image(img: &Image, exposure_ev: f32) -> ColorImage {
    let scale = exposure_ev.exp2();
    let px = img
        .pixels
        .iter()
        .map(|&c| {
            let [r, g, b] = to_srgb8(c, scale);
            Color32::from_rgb(r, g, b)
        })
        .collect();
    ColorImage::new([img.width as usize, img.height as usize], px)
}

impl GlintApp {
    /// Stores the image on screen as A.
    pub fn snapshot_a(&mut self) {
        if self.render.image.linear.is_empty() {
            self.compare.metrics = Some(Err("nothing rendered yet to snapshot".into()));
            return;
        }
        let c = &mut self.compare;
        c.snapshot = Some(Image {
            width: self.render.image.width,
            height: self.render.image.height,
            pixels: self.render.image.linear.clone(),
            eight_bit: false,
        });
        c.snapshot_texture = None;
        c.inputs += 1;
        if c.mode == CompareMode::Off {
            c.mode = CompareMode::Split;
        }
    }

    /// Loads a PNG or EXR reference and switches to its difference view; a failure is shown
    /// in the panel and keeps the previous reference.
    pub fn load_reference(&mut self, path: PathBuf) {
        match Image::load(&path) {
            Ok(img) => {
                self.messages.push(format!(
                    "reference {} ({}x{}{})",
                    path.display(),
                    img.width,
                    img.height,
                    if img.eight_bit { ", 8-bit" } else { "" }
                ));
                self.compare.reference = Some((path, img));
                self.compare.mode = CompareMode::DiffReference;
                self.compare.inputs += 1;
                self.compare.computed = None;
            }
            Err(e) => self.compare.metrics = Some(Err(format!("cannot load the reference {e}"))),
        }
    }

    /// The live image as exported at the current exposure (what A and the reference are
    /// compared with).
    fn live_image(&self) -> Image {
        let scale = self.render.image.exposure_ev().exp2();
        Image {
            width: self.render.image.width,
            height: self.render.image.height,
            pixels: self.render.image.linear.iter().map(|c| *c * scale).collect(),
            eight_bit: false,
        }
    }

    /// Recomputes the metrics and heat map when the live image, the exposure, the mode or the
    /// target changed (at most every [`REFRESH`] while tiles stream in).
    fn refresh_compare(&mut self, ctx: &egui::Context) {
        let key = (
            self.compare.mode,
            self.render.image.tiles_uploaded,
            self.render.image.exposure_ev(),
            self.compare.inputs,
        );
        if self.compare.computed == Some(key) {
            return;
        }
        if let Some(t) = self.compare.computed_at
            && t.elapsed() < REFRESH
            && self.compare.computed.is_some_and(|k| k.0 == key.0 && k.3 == key.3)
        {
            ctx.request_repaint_after(REFRESH - t.elapsed());
            return;
        }
        self.compare.computed = Some(key);
        self.compare.computed_at = Some(Instant::now());
        if self.compare.target().is_none() {
            self.compare.metrics = None;
            return;
        }
        if self.render.image.linear.is_empty() {
            return;
        }
        let (metrics, map) = self.compare_now();
        self.compare.updates += 1;
        self.compare.metrics = Some(metrics);
        let Some(map) = map else {
            self.compare.diff_texture = None;
            return;
        };
        self.compare.heat_scale = map.scale;
        let img = ColorImage::from_rgb([map.width as usize, map.height as usize], &map.rgb);
        match &mut self.compare.diff_texture {
            Some(t) if t.size() == img.size => t.set(img, TextureOptions::NEAREST),
            t => *t = Some(ctx.load_texture("glint-difference", img, TextureOptions::NEAREST)),
        }
    }

    fn heat_scale(&self) -> Option<f32> {
        (!self.compare.heat_scale_auto).then_some(self.compare.heat_scale_manual.max(1e-6))
    }

    /// The metrics of the live image against the target, and the heat map in the difference
    /// modes.
    fn compare_now(&self) -> (Result<Metrics, String>, Option<compare::DiffHeatMap>) {
        let Some(target) = self.compare.target() else {
            return (Err("nothing to compare with".into()), None);
        };
        let scale = self.render.image.exposure_ev().exp2();
        // A was captured without exposure; compare it as shown, like the live image.
        let scaled;
        let target = if self.compare.mode == CompareMode::DiffReference {
            target
        } else {
            scaled = Image {
                width: target.width,
                height: target.height,
                pixels: target.pixels.iter().map(|c| *c * scale).collect(),
                eight_bit: target.eight_bit,
            };
            &scaled
        };
        let live = self.live_image();
        let metrics = compare::compare_to_reference(&live, target).map_err(|e| e.to_string());
        let map = matches!(
            self.compare.mode,
            CompareMode::DiffSnapshot | CompareMode::DiffReference
        )
        .then(|| compare::heat_map_to_reference(&live, target, self.heat_scale()).ok())
        .flatten();
        (metrics, map)
    }

    /// The Compare section: snapshot, mode, divider, reference file, metrics.
    pub(super) fn compare_ui(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| {
            if ui.button("Snapshot A").clicked() {
                self.snapshot_a();
            }
            if self.compare.snapshot.is_some() && ui.button("Clear A").clicked() {
                self.compare.snapshot = None;
                self.compare.inputs += 1;
                if matches!(self.compare.mode, CompareMode::Split | CompareMode::DiffSnapshot) {
                    self.compare.mode = CompareMode::Off;
                }
            }
        });
        let has_a = self.compare.snapshot.is_some();
        let has_ref = self.compare.reference.is_some();
        let c = &mut self.compare;
        ui.radio_value(&mut c.mode, CompareMode::Off, "live image");
        ui.add_enabled_ui(has_a, |ui| {
            ui.radio_value(&mut c.mode, CompareMode::Split, "split A | live");
            ui.radio_value(&mut c.mode, CompareMode::DiffSnapshot, "difference vs A");
        });
        ui.add_enabled_ui(has_ref, |ui| {
            ui.radio_value(&mut c.mode, CompareMode::DiffReference, "difference vs reference");
        });
        if c.mode == CompareMode::Split {
            ui.add(egui::Slider::new(&mut c.split, 0.0..=1.0).text("split position"));
        }
        if matches!(c.mode, CompareMode::DiffSnapshot | CompareMode::DiffReference) {
            let before = (c.heat_scale_auto, c.heat_scale_manual);
            ui.horizontal(|ui| {
                ui.checkbox(&mut c.heat_scale_auto, "auto scale");
                if !c.heat_scale_auto {
                    let l = ui.label("heat map scale");
                    ui.add(
                        egui::DragValue::new(&mut c.heat_scale_manual)
                            .speed(0.001)
                            .range(1e-6..=1e6),
                    )
                    .labelled_by(l.id);
                }
            });
            if (c.heat_scale_auto, c.heat_scale_manual) != before {
                c.inputs += 1;
            }
        }
        if ui
            .add_enabled(!self.dialogs.is_busy(), egui::Button::new("Choose reference…"))
            .on_hover_text("A PNG or EXR to compare the live image with")
            .clicked()
        {
            self.ask_path(super::dialogs::DialogPurpose::CompareReference);
        }
        if let Some((p, r)) = &self.compare.reference {
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            ui.weak(format!(
                "reference: {name} {}x{}{}",
                r.width,
                r.height,
                if r.eight_bit {
                    " (8-bit: the image is clamped to [0, 1])"
                } else {
                    ""
                }
            ));
        }
        self.compare_metrics_ui(ui);
    }

    fn compare_metrics_ui(&self, ui: &mut Ui) {
        let against = match self.compare.mode {
            CompareMode::Off => return,
            CompareMode::Split | CompareMode::DiffSnapshot => "A",
            CompareMode::DiffReference => "reference",
        };
        if let Some(problem) = self.compare_problem() {
            ui.colored_label(Color32::from_rgb(255, 110, 110), problem);
            return;
        }
        match &self.compare.metrics {
            Some(Ok(m)) => {
                ui.label(format!("RMSE vs {against}: {:.6}", m.rmse));
                let psnr = m.psnr_db.map_or("inf".to_string(), |p| format!("{p:.2} dB"));
                ui.label(format!(
                    "relMSE {:.6}  PSNR {psnr}  max {:.4}",
                    m.rel_mse, m.max_abs_diff
                ));
                if matches!(
                    self.compare.mode,
                    CompareMode::DiffSnapshot | CompareMode::DiffReference
                ) {
                    let how = if self.compare.heat_scale_auto {
                        "auto: 99% of pixels below it"
                    } else {
                        "fixed"
                    };
                    ui.weak(format!(
                        "heat map: black = equal, pale yellow = luminance difference {:.4} or more ({how})",
                        self.compare.heat_scale
                    ));
                }
                if self.compare.mode == CompareMode::DiffReference
                    && self.compare.reference.as_ref().is_some_and(|(_, r)| r.eight_bit)
                {
                    ui.weak(format!(
                        "an 8-bit reference differs by up to {:.4} per channel from quantisation alone",
                        compare::EIGHT_BIT_TOLERANCE
                    ));
                }
            }
            Some(Err(e)) => {
                ui.colored_label(Color32::from_rgb(255, 110, 110), e.as_str());
            }
            None => {}
        }
    }

    /// Draws A (split) or the heat map over the live image in `rect`, and the divider.
    pub(super) fn compare_viewport_ui(&mut self, ui: &mut Ui, rect: Rect) {
        let ctx = ui.ctx().clone();
        self.refresh_compare(&ctx);
        let same_size = |img: &Image| (img.width, img.height) == (self.render.image.width, self.render.image.height);
        match self.compare.mode {
            CompareMode::Off => {}
            CompareMode::Split => {
                let Some(a) = &self.compare.snapshot else { return };
                if !same_size(a) {
                    return;
                }
                let ev = self.render.image.exposure_ev();
                if self.compare.snapshot_texture.as_ref().is_none_or(|(e, _)| *e != ev) {
                    let t = ctx.load_texture("glint-snapshot-a", srgb_image(a, ev), TextureOptions::LINEAR);
                    self.compare.snapshot_texture = Some((ev, t));
                }
                self.split_ui(ui, rect);
            }
            CompareMode::DiffSnapshot | CompareMode::DiffReference => {
                if self.compare.metrics.as_ref().is_some_and(|m| m.is_ok())
                    && let Some(t) = &self.compare.diff_texture
                {
                    let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
                    ui.painter().image(t.id(), rect, uv, Color32::WHITE);
                }
            }
        }
    }

    fn split_ui(&mut self, ui: &mut Ui, rect: Rect) {
        let Some((_, tex)) = &self.compare.snapshot_texture else {
            return;
        };
        let s = self.compare.split.clamp(0.0, 1.0);
        let x = rect.min.x + s * rect.width();
        let left = Rect::from_min_max(rect.min, Pos2::new(x, rect.max.y));
        let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(s, 1.0));
        ui.painter().image(tex.id(), left, uv, Color32::WHITE);
        // The divider: a handle wider than the line, registered after the viewport so it wins
        // the drag over camera orbiting.
        let handle = Rect::from_center_size(Pos2::new(x, rect.center().y), Vec2::new(12.0, rect.height()));
        let id = egui::Id::unique("glint-split-divider");
        let r = ui
            .interact(handle, id, Sense::drag())
            .on_hover_cursor(egui::CursorIcon::ResizeHorizontal);
        ui.ctx().accesskit_node_builder(r.id, |b| b.set_label("split divider"));
        if r.dragged() && rect.width() > 0.0 {
            self.compare.split = (s + r.drag_delta().x / rect.width()).clamp(0.0, 1.0);
        }
        let painter = ui.painter_at(rect);
        let color = if r.hovered() || r.dragged() {
            Color32::WHITE
        } else {
            Color32::from_gray(200)
        };
        painter.line_segment(
            [Pos2::new(x, rect.min.y), Pos2::new(x, rect.max.y)],
            Stroke::new(2.0, color),
        );
        let font = egui::FontId::proportional(14.0);
        let pad = Vec2::new(6.0, 4.0);
        painter.text(
            rect.min + pad,
            egui::Align2::LEFT_TOP,
            "A",
            font.clone(),
            Color32::WHITE,
        );
        painter.text(
            Pos2::new(rect.max.x, rect.min.y) + Vec2::new(-pad.x, pad.y),
            egui::Align2::RIGHT_TOP,
            "live",
            font,
            Color32::WHITE,
        );
    }

    /// Why the current comparison cannot be shown (a size mismatch), if so.
    pub fn compare_problem(&self) -> Option<String> {
        let size = (self.render.image.width, self.render.image.height);
        let target = match self.compare.mode {
            CompareMode::Off => return None,
            CompareMode::Split | CompareMode::DiffSnapshot => ("A", self.compare.snapshot.as_ref()?),
            CompareMode::DiffReference => ("the reference", self.compare.reference.as_ref().map(|(_, r)| r)?),
        };
        ((target.1.width, target.1.height) != size).then(|| {
            format!(
                "{} is {}x{}, the image {}x{}: nothing to compare (snapshot again, or change the resolution back)",
                target.0, target.1.width, target.1.height, size.0, size.1
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_left_of_the_divider_show_a() {
        let mut c = CompareState::default();
        assert_eq!((c.side_at(31.9, 64.0), c.side_at(32.0, 64.0)), (Side::A, Side::Live));
        c.split = 0.0;
        assert_eq!(c.side_at(0.0, 64.0), Side::Live);
        c.split = 2.0;
        assert_eq!(c.side_at(63.9, 64.0), Side::A);
    }
}
