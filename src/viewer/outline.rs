//! The selection outline: the object under each pixel's centre (the same primary ray as
//! picking, through the tracer's geometry), and the pixels of the selected object that touch
//! another object or the background, drawn in the selection colour over the image. The ids
//! are cast off the UI thread whenever the scene or its render size changes; the mask is
//! recomputed from them when the selection changes.

use crate::scene::geometry::TraversalCost;
use crate::scene::{PrimRef, Scene};
use rayon::prelude::*;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, channel};

/// The id of a pixel whose primary ray hits nothing.
pub const NO_OBJECT: u32 = u32::MAX;

/// The object (`[[objects]]` index) the picking ray through film position (`fx`, `fy`)
/// hits first: the lens centre's ray, through the tracer's geometry.
pub fn object_at(scene: &Scene, fx: f32, fy: f32) -> Option<u32> {
    let ray = scene.camera.generate_ray(fx, fy, (0.5, 0.5));
    let mut cost = TraversalCost::default();
    match scene.intersect(&ray, f32::INFINITY, &mut cost)?.prim {
        PrimRef::Sphere(s) => Some(scene.geometry.spheres[s as usize].object),
        PrimRef::Triangle(t) => Some(scene.geometry.triangle_object(t)),
    }
}

/// The object index (`[[objects]]` order) under each pixel's centre, row-major.
pub fn object_ids(scene: &Scene) -> Vec<u32> {
    let (w, h) = (scene.settings.width, scene.settings.height);
    (0..w * h)
        .into_par_iter()
        .map(|i| object_at(scene, (i % w) as f32 + 0.5, (i / w) as f32 + 0.5).unwrap_or(NO_OBJECT))
        .collect()
}

/// The outline of `object` in an id buffer of `width` columns: its pixels with a 4-neighbour
/// (or the image border) that is not it.
pub fn outline_mask(ids: &[u32], width: usize, object: u32) -> Vec<bool> {
    if width == 0 {
        return Vec::new();
    }
    let height = ids.len() / width;
    let at = |x: usize, y: usize| ids[y * width + x];
    (0..ids.len())
        .map(|i| {
            let (x, y) = (i % width, i / width);
            ids[i] == object
                && (x == 0
                    || y == 0
                    || x + 1 == width
                    || y + 1 == height
                    || at(x - 1, y) != object
                    || at(x + 1, y) != object
                    || at(x, y - 1) != object
                    || at(x, y + 1) != object)
        })
        .collect()
}

/// The id buffer of the current scene, and the one being cast.
#[derive(Default)]
pub struct OutlineState {
    /// The ids, the scene they were cast for, and the buffer's width.
    ids: Option<(Arc<Scene>, Arc<Vec<u32>>, usize)>,
    pending: Option<(Arc<Scene>, Receiver<Vec<u32>>)>,
    /// The outline texture and what it shows (scene, object).
    texture: Option<(egui::TextureHandle, usize, Vec<u32>)>,
}

impl OutlineState {
    /// Casts the ids of `scene` in the background unless they are cast or being cast.
    pub fn follow(&mut self, scene: &Arc<Scene>, wake: &crate::tracer::worker::Wake) {
        let current = |s: &Arc<Scene>| Arc::ptr_eq(s, scene);
        if self.ids.as_ref().is_some_and(|(s, ..)| current(s)) {
            return;
        }
        if let Some((s, rx)) = &self.pending {
            if !current(s) {
                self.pending = None;
            } else if let Ok(ids) = rx.try_recv() {
                let width = scene.settings.width as usize;
                self.ids = Some((scene.clone(), Arc::new(ids), width));
                self.pending = None;
                self.texture = None;
                return;
            } else {
                return;
            }
        }
        let (tx, rx) = channel();
        let (s, wake) = (scene.clone(), wake.clone());
        let _ = std::thread::Builder::new().name("glint-outline".into()).spawn(move || {
            let _ = tx.send(object_ids(&s));
            wake();
        });
        self.pending = Some((scene.clone(), rx));
    }

    /// The id buffer for `scene`, once cast.
    pub fn ids(&self, scene: &Arc<Scene>) -> Option<(&[u32], usize)> {
        self.ids
            .as_ref()
            .filter(|(s, ..)| Arc::ptr_eq(s, scene))
            .map(|(_, ids, w)| (ids.as_slice(), *w))
    }

    /// Paints the outlines of `objects` over the image drawn in `rect`.
    pub fn paint(
        &mut self,
        ui: &egui::Ui,
        scene: &Arc<Scene>,
        objects: &[usize],
        rect: egui::Rect,
        color: egui::Color32,
    ) {
        let Some((ids, width)) = self.ids(scene) else { return };
        let key = (
            Arc::as_ptr(scene) as usize,
            objects.iter().map(|&o| o as u32).collect::<Vec<_>>(),
        );
        if self.texture.as_ref().is_none_or(|(_, s, o)| (*s, o) != (key.0, &key.1)) {
            let mut mask = vec![false; ids.len()];
            for &o in &key.1 {
                for (m, b) in mask.iter_mut().zip(outline_mask(ids, width, o)) {
                    *m |= b;
                }
            }
            let height = ids.len() / width.max(1);
            let pixels = mask
                .iter()
                .map(|&m| if m { color } else { egui::Color32::TRANSPARENT })
                .collect();
            let image = egui::ColorImage::new([width, height], pixels);
            let tex = ui
                .ctx()
                .load_texture("glint-outline", image, egui::TextureOptions::NEAREST);
            self.texture = Some((tex, key.0, key.1));
        }
        if let Some((tex, ..)) = &self.texture {
            let uv = egui::Rect::from_min_max(egui::Pos2::ZERO, egui::Pos2::new(1.0, 1.0));
            ui.painter_at(rect).image(tex.id(), rect, uv, egui::Color32::WHITE);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_outline_is_the_objects_border_pixels() {
        // A 3 x 3 block of object 1 inside a 5 x 5 image of background.
        let n = NO_OBJECT;
        #[rustfmt::skip]
        let ids = vec![
            n, n, n, n, n,
            n, 1, 1, 1, n,
            n, 1, 1, 1, n,
            n, 1, 1, 1, 2,
            n, n, n, n, n,
        ];
        let m = outline_mask(&ids, 5, 1);
        let drawn: Vec<usize> = (0..25).filter(|&i| m[i]).collect();
        // Every block pixel but the centre.
        assert_eq!(drawn, [6, 7, 8, 11, 13, 16, 17, 18]);
        // An object touching the image border is outlined there too.
        assert_eq!(outline_mask(&ids, 5, 2).iter().filter(|&&b| b).count(), 1);
        assert!(outline_mask(&ids, 5, 7).iter().all(|&b| !b));
    }
}
