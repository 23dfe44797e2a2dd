//! The viewport's render resolution: the viewport's size in physical pixels (HiDPI aware)
//! divided by a pixel size, as Cycles' viewport does, with the camera widened where the final
//! render is wider than the viewport so the final frame always fits; and the final render's
//! frame inside the viewport ("camera frame"). Pure functions: the viewer applies them to the
//! description it sends to the builder, never to the document.

use crate::scene::{MAX_IMAGE_SIDE, MAX_PIXELS};
use crate::scene_desc::SceneDesc;

/// How the viewport's render resolution follows its size.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PixelSize {
    /// One render pixel per point: the screen's scale factor rounded (1 on a normal display,
    /// 2 on a HiDPI one), as Blender's automatic pixel size. While the camera is dragged the
    /// worker's coarse previews (blocks of 2 to 8 render pixels, the finest the measured cost
    /// allows in a frame) keep the interaction smooth; the full resolution follows once the
    /// drag stops.
    #[default]
    Auto,
    /// One render pixel per physical pixel.
    X1,
    /// One render pixel per 2 x 2 physical pixels.
    X2,
    /// One render pixel per 4 x 4 physical pixels.
    X4,
    /// The scene's `[render]` size, scaled to fit (what the final render and `glint render`
    /// produce; the image comparisons use it, since a reference has its own size).
    Scene,
}

impl PixelSize {
    pub const ALL: [PixelSize; 5] = [
        PixelSize::Auto,
        PixelSize::X1,
        PixelSize::X2,
        PixelSize::X4,
        PixelSize::Scene,
    ];

    pub fn label(self) -> &'static str {
        match self {
            PixelSize::Auto => "Auto",
            PixelSize::X1 => "1x",
            PixelSize::X2 => "2x",
            PixelSize::X4 => "4x",
            PixelSize::Scene => "Scene resolution",
        }
    }

    /// Physical pixels per render pixel (on each axis) for a screen of `pixels_per_point`;
    /// None for [`PixelSize::Scene`].
    pub fn divider(self, pixels_per_point: f32) -> Option<f32> {
        match self {
            PixelSize::Auto => Some(pixels_per_point.round().max(1.0)),
            PixelSize::X1 => Some(1.0),
            PixelSize::X2 => Some(2.0),
            PixelSize::X4 => Some(4.0),
            PixelSize::Scene => None,
        }
    }
}

/// The render the viewport asks for in place of the scene's `[render]` size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewportFit {
    pub width: u32,
    pub height: u32,
    /// The vertical field of view that shows the whole final frame (the scene's own unless
    /// the final render is wider than the viewport).
    pub vfov_deg: f32,
}

/// The fit for a viewport of `physical` pixels (width, height) at `divider` physical pixels
/// per render pixel, for a scene whose final render is `final_size` with a vertical field of
/// view of `vfov_deg`. None when the viewport has no area.
pub fn fit(physical: (f32, f32), divider: f32, final_size: (u32, u32), vfov_deg: f32) -> Option<ViewportFit> {
    let (pw, ph) = physical;
    if !(pw >= 1.0 && ph >= 1.0 && divider >= 1.0) {
        return None;
    }
    let mut width = ((pw / divider).floor() as u32).clamp(1, MAX_IMAGE_SIDE);
    let mut height = ((ph / divider).floor() as u32).clamp(1, MAX_IMAGE_SIDE);
    // A huge screen at 1x stays within the pixel budget (coarser, same aspect).
    let pixels = width as u64 * height as u64;
    if pixels > MAX_PIXELS {
        let s = (MAX_PIXELS as f64 / pixels as f64).sqrt();
        width = ((width as f64 * s) as u32).max(1);
        height = ((height as f64 * s) as u32).max(1);
    }
    let view_aspect = width as f64 / height as f64;
    let final_aspect = final_size.0.max(1) as f64 / final_size.1.max(1) as f64;
    let half = (f64::from(vfov_deg).to_radians() * 0.5).tan();
    // Equal vertical fields of view show the same height; a wider final frame needs a taller
    // view so that its width fits.
    let widen = (final_aspect / view_aspect).max(1.0);
    let vfov = (2.0 * (half * widen).atan()).to_degrees() as f32;
    Some(ViewportFit {
        width,
        height,
        vfov_deg: vfov.min(179.0),
    })
}

/// The final render's frame inside the viewport's render, as fractions (width, height) of
/// the viewport, centred: where a still taken now would be cropped.
pub fn camera_frame(fit: &ViewportFit, final_size: (u32, u32), vfov_deg: f32) -> (f32, f32) {
    let height = (f64::from(vfov_deg).to_radians() * 0.5).tan() / (f64::from(fit.vfov_deg).to_radians() * 0.5).tan();
    let final_aspect = final_size.0.max(1) as f64 / final_size.1.max(1) as f64;
    let view_aspect = fit.width as f64 / fit.height as f64;
    let width = height * final_aspect / view_aspect;
    (width.min(1.0) as f32, height.min(1.0) as f32)
}

/// A viewport's physical size (width, height) and physical pixels per render pixel.
pub type PixelRule = ((f32, f32), f32);

/// The fit of `desc`'s final render (its `[render]` size and field of view) to a viewport.
pub fn fit_desc(desc: &SceneDesc, (physical, divider): PixelRule) -> Option<ViewportFit> {
    let r = &desc.render;
    fit(physical, divider, (r.width, r.height), desc.camera.vfov_deg)
}

/// `desc` as the viewport renders it: the fitted size and field of view.
pub fn apply(desc: &SceneDesc, fit: Option<&ViewportFit>) -> SceneDesc {
    let mut d = desc.clone();
    if let Some(f) = fit {
        d.render.width = f.width;
        d.render.height = f.height;
        d.camera.vfov_deg = f.vfov_deg;
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_render_follows_the_viewport_in_physical_pixels() {
        // A 950 x 700 point viewport on a 2x screen: Auto renders one pixel per point.
        let d = PixelSize::Auto.divider(2.0).expect("divider");
        let f = fit((1900.0, 1400.0), d, (640, 480), 40.0).expect("fit");
        assert_eq!((f.width, f.height), (950, 700));
        assert_eq!(PixelSize::Auto.divider(1.25), Some(1.0));
        // 4x is a quarter of the physical pixels on each axis.
        let f4 = fit(
            (1900.0, 1400.0),
            PixelSize::X4.divider(2.0).expect("4x"),
            (640, 480),
            40.0,
        )
        .expect("fit");
        assert_eq!((f4.width, f4.height), (475, 350));
        assert_eq!(PixelSize::Scene.divider(1.0), None);
        assert!(fit((0.0, 100.0), 1.0, (640, 480), 40.0).is_none());
    }

    #[test]
    fn a_final_frame_narrower_than_the_viewport_keeps_the_field_of_view() {
        // 4:3 final in a 2:1 viewport: same vertical fov, the frame spans the full height.
        let f = fit((1000.0, 500.0), 1.0, (640, 480), 40.0).expect("fit");
        assert_eq!(f.vfov_deg, 40.0);
        let (w, h) = camera_frame(&f, (640, 480), 40.0);
        assert!(
            (h - 1.0).abs() < 1e-6 && (w - (4.0 / 3.0) / 2.0).abs() < 1e-6,
            "{w} {h}"
        );
    }

    #[test]
    fn a_final_frame_wider_than_the_viewport_widens_the_view_to_fit_it() {
        // 2:1 final in a 1:1 viewport: the view's vertical fov grows so the frame's width fits.
        let f = fit((800.0, 800.0), 1.0, (1000, 500), 40.0).expect("fit");
        assert!(f.vfov_deg > 40.0);
        let (w, h) = camera_frame(&f, (1000, 500), 40.0);
        assert!((w - 1.0).abs() < 1e-5 && (h - 0.5).abs() < 1e-5, "{w} {h}");
        // The half-height of the frame in the view is tan(20 deg) / tan(vfov / 2).
        let expect = 20f64.to_radians().tan() / (f64::from(f.vfov_deg).to_radians() * 0.5).tan();
        assert!((f64::from(h) - expect).abs() < 1e-6);
    }

    #[test]
    fn a_huge_viewport_stays_within_the_pixel_limit() {
        let f = fit((16000.0, 12000.0), 1.0, (640, 480), 40.0).expect("fit");
        assert!(f.width as u64 * f.height as u64 <= MAX_PIXELS);
        assert!((f.width as f32 / f.height as f32 - 4.0 / 3.0).abs() < 0.01);
    }
}
