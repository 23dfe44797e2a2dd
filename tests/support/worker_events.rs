//! Event helpers shared by the worker tests.
#![allow(dead_code)] // each suite uses the part it needs

use glam::Vec3;
use glint::tracer::tiles::expand_tile;
use glint::tracer::worker::{RenderWorker, WorkerEvent};
use std::time::Duration;

/// Receives events until `stop` says so (panics after a very long silence: a hung worker).
pub fn collect_until(w: &mut RenderWorker, mut stop: impl FnMut(&WorkerEvent) -> bool) -> Vec<WorkerEvent> {
    let mut out = Vec::new();
    loop {
        let e = w
            .recv_timeout(Duration::from_secs(120))
            .expect("the worker went silent");
        let done = stop(&e);
        out.push(e);
        if done {
            return out;
        }
    }
}

pub fn converged(e: &WorkerEvent) -> bool {
    matches!(e, WorkerEvent::Status(s) if s.converged)
}

/// Paints a tile event into `image` (row-major, `width` pixels wide) as the viewer shows it:
/// its values expanded to one per pixel. Other events leave the image alone.
pub fn paint_tile(image: &mut [Vec3], width: u32, e: &WorkerEvent) {
    if let WorkerEvent::Tile {
        tile, stride, pixels, ..
    } = e
    {
        let shown = expand_tile(*tile, *stride, pixels);
        let tw = tile.width() as usize;
        for (i, y) in (tile.y0..tile.y1).enumerate() {
            let row = (y * width + tile.x0) as usize;
            image[row..row + tw].copy_from_slice(&shown[i * tw..(i + 1) * tw]);
        }
    }
}
