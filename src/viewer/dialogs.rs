//! Choosing files, and the Render Final dialog. Every path the viewer needs (a scene to open
//! or save, a model to import, a texture, a sky map, a reference image, where an image goes)
//! is chosen here, never typed into the main window: in the native dialog (`rfd`, through the
//! desktop portal) where there is one, else in Glint's own picker ([`FilePicker`]). Both answer
//! on a channel that [`GlintApp::poll_dialog`] reads, so what a choice does is written once.
//!
//! Which one: `GLINT_FILE_DIALOG=native` or `builtin` says so (the test suites use the
//! picker); otherwise the native dialog when a session bus is there for the portal to talk
//! over. A native dialog that answers "nothing chosen" faster than a person could cancel it
//! (under [`NATIVE_FAILURE_S`]) did not open: the picker takes over, now and from then on.

use super::app::GlintApp;
use super::document::Edit;
use super::file_picker::{FilePicker, PickMode};
use super::tasks::FinalSettings;
use egui::{Context, DragValue};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, channel};
use std::time::Instant;

/// Answers quicker than this from a native dialog mean it could not open.
pub const NATIVE_FAILURE_S: f64 = 0.25;

/// Which file chooser the viewer uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FileDialogs {
    /// The native dialog when the desktop can show one, else the picker.
    #[default]
    Auto,
    Native,
    /// Glint's own picker only.
    Builtin,
}

impl FileDialogs {
    /// From `GLINT_FILE_DIALOG` (`native`, `builtin`; anything else is `Auto`).
    pub fn from_env() -> Self {
        match std::env::var("GLINT_FILE_DIALOG").as_deref() {
            Ok("native") => Self::Native,
            Ok("builtin") => Self::Builtin,
            _ => Self::Auto,
        }
    }

    /// Whether to try the native dialog first.
    fn native(self) -> bool {
        match self {
            Self::Native => true,
            Self::Builtin => false,
            // The portal speaks over the session bus: without one there is no dialog.
            Self::Auto => std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_some(),
        }
    }
}

/// What a file is being chosen for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DialogPurpose {
    Open,
    /// File > Import Model: a mesh or glTF file added to the scene as an object.
    ImportModel,
    SaveAs,
    /// The albedo texture of material `i`.
    AlbedoTexture(usize),
    /// The environment's latitude-longitude map.
    EnvironmentMap,
    /// Where File > Export Image writes.
    ExportImage,
    /// Where the Render Final dialog writes (chosen in the dialog, rendered from it).
    RenderFinal,
    /// The Compare tool's reference image.
    CompareReference,
}

impl DialogPurpose {
    /// The chooser's title, whether it opens or saves, and the file kinds it offers.
    pub fn spec(self) -> (&'static str, PickMode, &'static [&'static str]) {
        const IMAGES: &[&str] = &["png", "exr"];
        match self {
            Self::Open => ("Open scene or model", PickMode::Open, &["toml", "obj", "gltf", "glb"]),
            Self::ImportModel => ("Import model", PickMode::Open, &["obj", "gltf", "glb"]),
            Self::SaveAs => ("Save scene as", PickMode::Save, &["toml"]),
            Self::AlbedoTexture(_) => (
                "Albedo texture",
                PickMode::Open,
                &super::material_texture::TEXTURE_EXTENSIONS,
            ),
            Self::EnvironmentMap => ("Sky map", PickMode::Open, &["hdr", "exr"]),
            Self::ExportImage => ("Export image", PickMode::Save, IMAGES),
            Self::RenderFinal => ("Render final to", PickMode::Save, IMAGES),
            Self::CompareReference => ("Reference image", PickMode::Open, IMAGES),
        }
    }
}

/// A chooser that has not answered yet.
pub struct PendingDialog {
    pub purpose: DialogPurpose,
    rx: Receiver<Option<PathBuf>>,
    /// When a native dialog was opened (None: the picker).
    native_since: Option<Instant>,
}

/// The dialogs' state in the app.
#[derive(Default)]
pub struct DialogState {
    pub backend: FileDialogs,
    pub pending: Option<PendingDialog>,
    pub picker: Option<FilePicker>,
    /// A native dialog failed to open: the picker from now on.
    native_failed: bool,
    /// The Render Final dialog is open.
    pub render_final_open: bool,
}

impl DialogState {
    pub fn new(backend: FileDialogs) -> Self {
        Self {
            backend,
            ..Default::default()
        }
    }

    /// Whether a chooser is waiting for an answer.
    pub fn is_busy(&self) -> bool {
        self.pending.is_some()
    }
}

impl GlintApp {
    /// Asks for a file for `purpose` (one chooser at a time).
    pub(super) fn ask_path(&mut self, purpose: DialogPurpose) {
        if self.dialogs.pending.is_some() {
            return;
        }
        let native = self.dialogs.backend.native() && !self.dialogs.native_failed;
        let rx = if native {
            native_dialog(purpose, self.wake.clone())
        } else {
            self.open_picker(purpose)
        };
        self.dialogs.pending = Some(PendingDialog {
            purpose,
            rx,
            native_since: native.then(Instant::now),
        });
    }

    fn open_picker(&mut self, purpose: DialogPurpose) -> Receiver<Option<PathBuf>> {
        let (tx, rx) = channel();
        let (title, mode, extensions) = purpose.spec();
        let (dir, name) = self.picker_start(purpose);
        let picker = FilePicker::new(title, mode, extensions, dir, &name, tx);
        if self.log_ui {
            eprintln!("file picker \"{title}\" in {}", picker.dir().display());
        }
        self.dialogs.picker = Some(picker);
        rx
    }

    /// Where the picker starts (the scene's folder, else the working folder) and the name it
    /// proposes when saving.
    fn picker_start(&self, purpose: DialogPurpose) -> (PathBuf, String) {
        let scene_dir = self
            .doc
            .scene_path
            .as_deref()
            .and_then(Path::parent)
            .map(Path::to_path_buf);
        let dir = scene_dir
            .filter(|d| !d.as_os_str().is_empty())
            .or_else(|| std::env::current_dir().ok())
            .unwrap_or_default();
        let file_name = |p: &Path| p.file_name().map(|n| n.to_string_lossy().into_owned());
        let name = match purpose {
            DialogPurpose::SaveAs => self.doc.scene_path.as_deref().and_then(file_name),
            DialogPurpose::ExportImage => file_name(&self.export_path),
            DialogPurpose::RenderFinal => file_name(&self.final_path),
            _ => None,
        };
        (dir, name.unwrap_or_default())
    }

    /// Takes a chooser's answer, if it has one, and acts on it.
    pub(super) fn poll_dialog(&mut self) {
        let Some(d) = &self.dialogs.pending else { return };
        let picked = match d.rx.try_recv() {
            Ok(p) => p,
            Err(std::sync::mpsc::TryRecvError::Empty) => return,
            Err(std::sync::mpsc::TryRecvError::Disconnected) => None,
        };
        let purpose = d.purpose;
        let failed = picked.is_none()
            && d.native_since
                .is_some_and(|t| t.elapsed().as_secs_f64() < NATIVE_FAILURE_S);
        self.dialogs.pending = None;
        if failed {
            self.dialogs.native_failed = true;
            self.messages
                .push("no native file dialog here: using Glint's file picker".into());
            self.ask_path(purpose);
            return;
        }
        match picked {
            Some(p) => self.use_path(purpose, p),
            None => self.messages.push("no file chosen".into()),
        }
    }

    /// What a chosen file does.
    fn use_path(&mut self, purpose: DialogPurpose, p: PathBuf) {
        match purpose {
            DialogPurpose::Open => self.open_dropped_or_picked(p),
            DialogPurpose::ImportModel => self.add_mesh(&p.display().to_string()),
            DialogPurpose::SaveAs => self.save_as(p),
            DialogPurpose::AlbedoTexture(i) => self.set_albedo_texture(i, &p),
            DialogPurpose::ExportImage => {
                self.export_path = p.clone();
                self.export_current(p);
            }
            DialogPurpose::RenderFinal => self.final_path = p,
            DialogPurpose::EnvironmentMap => {
                let map = std::path::absolute(&p).unwrap_or(p).display().to_string();
                self.doc.edit(Edit::Environment, |d| {
                    if let Some(e) = d.environment.as_mut() {
                        e.map = Some(map);
                        e.color = None;
                    }
                });
            }
            DialogPurpose::CompareReference => self.load_reference(p),
        }
    }

    /// The picker and the Render Final dialog, over everything else.
    pub(super) fn dialogs_ui(&mut self, ctx: &Context) {
        if let Some(p) = self.dialogs.picker.as_mut()
            && !p.ui(ctx)
        {
            self.dialogs.picker = None;
        }
        if self.dialogs.render_final_open {
            self.render_final_ui(ctx);
        }
    }

    fn render_final_ui(&mut self, ctx: &Context) {
        let mut open = true;
        let mut render = false;
        let mut choose = false;
        egui::Window::new("Render final")
            .id(egui::Id::unique("glint-render-final"))
            .collapsible(false)
            .resizable(false)
            .open(&mut open)
            .show(ctx, |ui| {
                let FinalSettings { width, height, spp, .. } = &mut self.final_settings;
                for (label, v, max) in [("final width", width, 16384u32), ("final height", height, 16384)] {
                    ui.horizontal(|ui| {
                        let l = ui.label(label);
                        ui.add(DragValue::new(v).range(1..=max)).labelled_by(l.id);
                    });
                }
                ui.horizontal(|ui| {
                    let l = ui.label("final spp");
                    ui.add(DragValue::new(spp).range(1..=1u32 << 20)).labelled_by(l.id);
                });
                ui.horizontal(|ui| {
                    ui.label("output");
                    ui.monospace(self.final_path.display().to_string());
                    choose = ui
                        .add_enabled(!self.dialogs.is_busy(), egui::Button::new("Choose…"))
                        .clicked();
                });
                ui.horizontal(|ui| {
                    render = ui.button("Render to file").clicked();
                    if ui.button("Close").clicked() {
                        self.dialogs.render_final_open = false;
                    }
                });
            });
        if !open {
            self.dialogs.render_final_open = false;
        }
        if choose {
            self.ask_path(DialogPurpose::RenderFinal);
        }
        if render {
            self.render_final(self.final_path.clone());
            self.dialogs.render_final_open = false;
        }
    }
}

/// The native dialog for `purpose` on its own thread (it blocks until answered).
fn native_dialog(purpose: DialogPurpose, wake: crate::tracer::worker::Wake) -> Receiver<Option<PathBuf>> {
    let (tx, rx) = channel();
    let (title, mode, extensions) = purpose.spec();
    let _ = std::thread::Builder::new().name("glint-dialog".into()).spawn(move || {
        let dialog = rfd::FileDialog::new().set_title(title).add_filter(title, extensions);
        let picked = match mode {
            PickMode::Open => dialog.pick_file(),
            PickMode::Save => dialog.save_file(),
        };
        let _ = tx.send(picked);
        wake();
    });
    rx
}
