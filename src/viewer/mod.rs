//! The egui/eframe viewer (feature `gui`).

/// Opens the viewer on `scene` (or the default scene).
pub fn run(_scene: Option<std::path::PathBuf>) -> Result<(), String> {
    Err("the viewer is not built yet".into())
}
