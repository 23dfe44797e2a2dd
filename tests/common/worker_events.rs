//! Event helpers shared by the worker tests.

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
