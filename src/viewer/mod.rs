//! The egui/eframe viewer (feature `gui`): panels, viewport navigation and selection, texture
//! upload of streamed tiles, files and exports. The tracer and the worker it drives know
//! nothing of this module.

mod app;
mod camera_ctl;
mod commands;
mod compare;
pub mod dialogs;
mod document;
pub mod file_picker;
mod gizmo;
mod gizmo_ui;
mod history;
mod image_view;
mod log_panel;
mod material_texture;
mod menus;
mod outline;
mod panels;
mod ray_tree;
mod renderer;
mod stats_panel;
mod tasks;
mod viewport;

pub use app::{AppOptions, GlintApp, Guarded, Selection};
pub use camera_ctl::{dolly, frame, orbit, pan};
pub use commands::Command;
pub use compare::{CompareMode, CompareState, Side};
pub use document::Document;
pub use gizmo::{
    Arrow, Handle, Mode as GizmoMode, arrows, axis_parameter, drag_offset, grab, length_at as gizmo_length, rings,
};
pub use gizmo_ui::{GizmoTarget, GizmoValue};
pub use log_panel::{Level, LogEntry, LogState};
pub use outline::{NO_OBJECT, OutlineState, object_ids, outline_mask};
pub use ray_tree::RayTreeState;
pub use renderer::{Progress, Renderer};
pub use stats_panel::{RenderStats, rate};
pub use tasks::{default_recovery_dir, read_recovery, recovery_file, write_recovery};
pub use viewport::{PixelSize, ViewportFit};

use std::path::PathBuf;

/// Opens the viewer on `scene` (or the default scene) and runs until the window closes.
pub fn run(scene: Option<PathBuf>) -> Result<(), String> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("Glint")
            .with_inner_size([1280.0, 800.0])
            .with_drag_and_drop(true),
        ..Default::default()
    };
    let app_options = AppOptions {
        recovery_dir: if std::env::var_os("GLINT_NO_RECOVERY").is_some() {
            None
        } else {
            default_recovery_dir()
        },
        pixel_size: PixelSize::default(),
        log_ui: std::env::var_os("GLINT_LOG_UI").is_some(),
        file_dialogs: dialogs::FileDialogs::from_env(),
    };
    eframe::run_native(
        "Glint",
        options,
        Box::new(move |cc| Ok(Box::new(GlintApp::new(&cc.egui_ctx, scene, app_options)))),
    )
    .map_err(|e| format!("cannot open the viewer window: {e}"))
}
