//! The viewer's commands: what a menu item, a toolbar button or a keyboard shortcut asks for,
//! as a value. The menus, the toolbar and the shortcut handler only queue commands
//! ([`GlintApp::ask`]); the frame loop applies them in one place once the panels are drawn
//! ([`GlintApp::apply`]), as egui's demo app does with its commands, so a menu, a button and
//! a key cannot disagree and none of them reaches into the state it does not show.

use super::app::{DialogPurpose, GlintApp, Guarded};
use super::document::Edit;
use super::gizmo::Mode;
use crate::scene_desc::ShadingOverride;
use crate::tracer::views::View;
use std::path::PathBuf;

/// One thing the user asked for.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// File > New: asks first when there are unsaved edits.
    New,
    /// File > Open: the file chooser.
    Open,
    /// File > Open Recent: that file (asks first when there are unsaved edits).
    OpenFile(PathBuf),
    ImportModel,
    Reload,
    Save,
    SaveAs,
    ExportImage,
    /// The Render Final dialog.
    RenderFinal,
    Undo,
    Redo,
    Duplicate,
    Delete,
    ToggleVisible,
    SelectAll,
    SelectNone,
    FrameAll,
    FrameSelected,
    ResetCamera,
    View(View),
    /// The global shading override's next value: per mesh, all flat, all smooth.
    CycleShading,
    Gizmo(Mode),
}

impl GlintApp {
    /// Queues `command`; the frame applies it after drawing the panels.
    pub(super) fn ask(&mut self, command: Command) {
        self.commands.push(command);
    }

    /// Applies the commands queued this frame, in order.
    pub(super) fn apply_commands(&mut self) {
        for c in std::mem::take(&mut self.commands) {
            self.apply(c);
        }
    }

    /// Does what `command` asks.
    pub fn apply(&mut self, command: Command) {
        match command {
            Command::New => self.guarded(Guarded::New),
            Command::Open => self.ask_path(DialogPurpose::Open),
            Command::OpenFile(p) => self.guarded(Guarded::Open(p)),
            Command::ImportModel => self.ask_path(DialogPurpose::ImportModel),
            Command::Reload => self.guarded(Guarded::Reload),
            Command::Save => self.save(),
            Command::SaveAs => self.ask_path(DialogPurpose::SaveAs),
            Command::ExportImage => self.ask_path(DialogPurpose::ExportImage),
            Command::RenderFinal => self.dialogs.render_final_open = true,
            Command::Undo => self.undo(),
            Command::Redo => self.redo(),
            Command::Duplicate => self.duplicate_selected(),
            Command::Delete => self.delete_selected(),
            Command::ToggleVisible => self.toggle_selected_visible(),
            Command::SelectAll => self.doc.select_all(),
            Command::SelectNone => self.doc.select_objects(&[]),
            Command::FrameAll => self.frame_scene(),
            Command::FrameSelected => self.frame_selected(),
            Command::ResetCamera => self.reset_camera(),
            Command::View(v) => {
                self.doc.edit(Edit::Render, |d| d.render.view = v);
            }
            Command::CycleShading => {
                self.doc.edit(Edit::Render, |d| {
                    d.render.shading = match d.render.shading {
                        ShadingOverride::Auto => ShadingOverride::Flat,
                        ShadingOverride::Flat => ShadingOverride::Smooth,
                        ShadingOverride::Smooth => ShadingOverride::Auto,
                    }
                });
            }
            Command::Gizmo(mode) => self.gizmo_mode = mode,
        }
    }
}
