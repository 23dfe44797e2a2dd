//! Glint's own file picker: a modal window that lists a folder (folders first, then the files
//! with the wanted extensions), walks up and down the tree, and takes a file name to open or
//! to save as. It stands in for the native dialog where there is none (a bare X server, no
//! desktop portal: see `tasks::native_dialogs`), and answers through the same channel a
//! native dialog's thread does, so the app handles both alike.
//!
//! The listing and the resolution of what was typed are plain functions, unit-tested below;
//! the window is kittest-tested in `tests/viewer/ui.rs`.

use egui::{Color32, Ui};
use std::path::{Path, PathBuf};
use std::sync::mpsc::Sender;

/// Whether the picker chooses an existing file or a name to write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PickMode {
    Open,
    Save,
}

/// One row of a listing.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Entry {
    pub name: String,
    pub is_dir: bool,
}

/// The folders and the files with one of `extensions` (lower case, no dot; empty: every
/// file) in `dir`, folders first, each group sorted without regard to case. Hidden entries
/// (a leading dot) are left out, as file dialogs do.
pub fn list(dir: &Path, extensions: &[&str]) -> std::io::Result<Vec<Entry>> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir)? {
        let Ok(e) = e else { continue };
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') {
            continue;
        }
        // Follows links, so a link to a folder lists as a folder.
        let is_dir = e.path().is_dir();
        if !is_dir && !has_extension(Path::new(&name), extensions) {
            continue;
        }
        out.push(Entry { name, is_dir });
    }
    out.sort_by(|a, b| {
        b.is_dir
            .cmp(&a.is_dir)
            .then_with(|| a.name.to_lowercase().cmp(&b.name.to_lowercase()))
            .then_with(|| a.name.cmp(&b.name))
    });
    Ok(out)
}

fn has_extension(path: &Path, extensions: &[&str]) -> bool {
    extensions.is_empty()
        || path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| extensions.iter().any(|x| x.eq_ignore_ascii_case(e)))
}

/// The path that the text `name`, typed or picked in folder `dir`, stands for: an absolute
/// path as it is, a relative one (a bare name, or `sub/name`) under `dir`. Opening needs an
/// existing file; saving needs a name in an existing folder and gets the first of
/// `extensions` added when it has none of them.
pub fn resolve(dir: &Path, name: &str, mode: PickMode, extensions: &[&str]) -> Result<PathBuf, String> {
    let name = name.trim();
    if name.is_empty() {
        return Err("type or pick a file name".into());
    }
    let mut path = if Path::new(name).is_absolute() {
        PathBuf::from(name)
    } else {
        dir.join(name)
    };
    match mode {
        PickMode::Open => {
            if path.is_dir() {
                return Err(format!("{} is a folder", path.display()));
            }
            if !path.is_file() {
                return Err(format!("no file {}", path.display()));
            }
        }
        PickMode::Save => {
            if path.is_dir() {
                return Err(format!("{} is a folder", path.display()));
            }
            if let Some(first) = extensions.first()
                && !has_extension(&path, extensions)
            {
                let mut with = path.into_os_string();
                with.push(format!(".{first}"));
                path = PathBuf::from(with);
            }
            match path.parent() {
                Some(p) if p.as_os_str().is_empty() || p.is_dir() => {}
                Some(p) => return Err(format!("no folder {}", p.display())),
                None => return Err("not a file name".into()),
            }
        }
    }
    Ok(path)
}

/// The picker's state while it is open.
pub struct FilePicker {
    pub title: String,
    pub mode: PickMode,
    extensions: Vec<&'static str>,
    dir: PathBuf,
    entries: Result<Vec<Entry>, String>,
    /// The file name field: what the choice resolves (see [`resolve`]).
    pub name: String,
    error: Option<String>,
    answer: Sender<Option<PathBuf>>,
}

impl FilePicker {
    /// A picker showing `dir` (or, when it cannot be listed, the current folder), answering on
    /// `answer` with the chosen path or None when cancelled.
    pub fn new(
        title: &str,
        mode: PickMode,
        extensions: &[&'static str],
        dir: PathBuf,
        name: &str,
        answer: Sender<Option<PathBuf>>,
    ) -> Self {
        let mut p = Self {
            title: title.to_string(),
            mode,
            extensions: extensions.to_vec(),
            dir: PathBuf::new(),
            entries: Ok(Vec::new()),
            name: name.to_string(),
            error: None,
            answer,
        };
        let start = if dir.is_dir() {
            dir
        } else {
            std::env::current_dir().unwrap_or_else(|_| PathBuf::from("/"))
        };
        p.show(start);
        p
    }

    /// The folder shown.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn show(&mut self, dir: PathBuf) {
        // An absolute folder, so "up" always has somewhere to go until the root.
        let dir = std::path::absolute(&dir).unwrap_or(dir);
        self.entries = list(&dir, &self.extensions).map_err(|e| format!("cannot list {}: {e}", dir.display()));
        self.dir = dir;
        self.error = None;
    }

    /// Goes to the parent folder.
    pub fn up(&mut self) {
        if let Some(p) = self.dir.parent() {
            self.show(p.to_path_buf());
        }
    }

    /// Tries the current name: sends the path and returns true when it resolves.
    pub fn choose(&mut self) -> bool {
        // A folder name typed or picked opens that folder rather than failing.
        let typed = self.dir.join(self.name.trim());
        if !self.name.trim().is_empty() && typed.is_dir() {
            self.show(typed);
            self.name.clear();
            return false;
        }
        match resolve(&self.dir, &self.name, self.mode, &self.extensions) {
            Ok(path) => {
                let _ = self.answer.send(Some(path));
                true
            }
            Err(e) => {
                self.error = Some(e);
                false
            }
        }
    }

    /// Closes without a choice.
    pub fn cancel(&self) {
        let _ = self.answer.send(None);
    }

    /// Draws the picker; returns false once it has answered (chosen, or cancelled: *Cancel*,
    /// Escape or the window's close button).
    pub fn ui(&mut self, ctx: &egui::Context) -> bool {
        let mut open = true;
        let mut outcome = Outcome::Pending;
        egui::Window::new(self.title.clone())
            .id(egui::Id::unique("glint-file-picker"))
            .collapsible(false)
            .resizable(true)
            .default_size([520.0, 420.0])
            .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
            .open(&mut open)
            .show(ctx, |ui| outcome = self.contents(ui));
        if ctx.input_mut(|i| i.consume_key(egui::Modifiers::NONE, egui::Key::Escape)) {
            outcome = Outcome::Cancel;
        }
        match outcome {
            Outcome::Try if self.choose() => false,
            Outcome::Cancel => {
                self.cancel();
                false
            }
            // The window's close button.
            _ if !open => {
                self.cancel();
                false
            }
            _ => true,
        }
    }

    fn contents(&mut self, ui: &mut Ui) -> Outcome {
        let mut outcome = Outcome::Pending;
        ui.horizontal(|ui| {
            if ui.button("Up").on_hover_text("The parent folder").clicked() {
                self.up();
            }
            ui.label(self.dir.display().to_string());
        });
        ui.separator();
        let mut enter = None;
        // A list of fixed height: the window keeps its size and place (it is centred) as
        // folders with more or fewer entries are shown.
        egui::ScrollArea::vertical()
            .id_salt("glint-file-picker-list")
            .min_scrolled_height(280.0)
            .max_height(280.0)
            .auto_shrink([false, false])
            .show(ui, |ui| match &self.entries {
                Err(e) => {
                    ui.colored_label(Color32::from_rgb(255, 110, 110), e.as_str());
                }
                Ok(entries) if entries.is_empty() => {
                    ui.weak("(no folders or matching files here)");
                }
                Ok(entries) => {
                    for e in entries {
                        let label = if e.is_dir {
                            format!("{}/", e.name)
                        } else {
                            e.name.clone()
                        };
                        let selected = !e.is_dir && self.name == e.name;
                        let r = ui.selectable_label(selected, label);
                        if e.is_dir && r.clicked() {
                            enter = Some(e.name.clone());
                        } else if r.double_clicked() {
                            self.name = e.name.clone();
                            outcome = Outcome::Try;
                        } else if r.clicked() {
                            self.name = e.name.clone();
                        }
                    }
                }
            });
        if let Some(name) = enter {
            let dir = self.dir.join(name);
            self.show(dir);
        }
        ui.separator();
        ui.horizontal(|ui| {
            let l = ui.label("file name");
            let r = ui
                .add(egui::TextEdit::singleline(&mut self.name).desired_width(300.0))
                .labelled_by(l.id);
            if r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                outcome = Outcome::Try;
            }
        });
        if !self.extensions.is_empty() {
            ui.weak(format!("files: {}", self.extensions.join(", ")));
        }
        if let Some(e) = &self.error {
            ui.colored_label(Color32::from_rgb(255, 110, 110), e.as_str());
        }
        ui.horizontal(|ui| {
            let verb = match self.mode {
                PickMode::Open => "Open file",
                PickMode::Save => "Save file",
            };
            if ui.button(verb).clicked() {
                outcome = Outcome::Try;
            }
            if ui.button("Cancel").clicked() {
                outcome = Outcome::Cancel;
            }
        });
        outcome
    }
}

/// What a frame of the picker asked for.
enum Outcome {
    Pending,
    /// Try the name in the field (a button, Enter, a double click).
    Try,
    Cancel,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("glint-picker-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("scratch");
        d
    }

    #[test]
    fn lists_folders_first_then_matching_files_without_hidden_ones() {
        let d = scratch("list");
        for f in ["b.toml", "A.TOML", "c.obj", "notes.txt", ".hidden.toml"] {
            std::fs::write(d.join(f), "").expect("write");
        }
        std::fs::create_dir(d.join("zeta")).expect("dir");
        std::fs::create_dir(d.join("Alpha")).expect("dir");
        std::fs::create_dir(d.join(".git")).expect("dir");
        let names = |v: Vec<Entry>| v.into_iter().map(|e| e.name).collect::<Vec<_>>();
        let scenes = list(&d, &["toml", "obj"]).expect("lists");
        assert_eq!(names(scenes), ["Alpha", "zeta", "A.TOML", "b.toml", "c.obj"]);
        let all = list(&d, &[]).expect("lists");
        assert_eq!(names(all), ["Alpha", "zeta", "A.TOML", "b.toml", "c.obj", "notes.txt"]);
        assert!(list(&d.join("missing"), &[]).is_err());
    }

    #[test]
    fn resolves_what_was_typed_for_opening_and_saving() {
        let d = scratch("resolve");
        std::fs::write(d.join("scene.toml"), "").expect("write");
        std::fs::create_dir(d.join("sub")).expect("dir");
        let open = |n: &str| resolve(&d, n, PickMode::Open, &["toml"]);
        assert_eq!(open("scene.toml"), Ok(d.join("scene.toml")));
        let abs = d.join("scene.toml").display().to_string();
        assert_eq!(open(&abs), Ok(d.join("scene.toml")));
        assert!(open("missing.toml").expect_err("no such file").contains("no file"));
        assert!(open("sub").expect_err("a folder").contains("folder"));
        assert!(open("  ").is_err());
        let save = |n: &str| resolve(&d, n, PickMode::Save, &["png", "exr"]);
        assert_eq!(save("out"), Ok(d.join("out.png")), "the first extension is added");
        assert_eq!(save("out.EXR"), Ok(d.join("out.EXR")));
        assert_eq!(save("sub/out.png"), Ok(d.join("sub/out.png")));
        assert!(save("nowhere/out.png").expect_err("no folder").contains("no folder"));
    }

    #[test]
    fn choosing_enters_folders_and_answers_with_the_path() {
        let d = scratch("choose");
        std::fs::create_dir(d.join("models")).expect("dir");
        std::fs::write(d.join("models/box.obj"), "").expect("write");
        let (tx, rx) = std::sync::mpsc::channel();
        let mut p = FilePicker::new("Open", PickMode::Open, &["obj"], d.clone(), "", tx);
        p.name = "models".into();
        assert!(!p.choose(), "a folder name opens the folder");
        assert_eq!(p.dir(), d.join("models"));
        p.name = "box.obj".into();
        assert!(p.choose());
        assert_eq!(rx.try_recv(), Ok(Some(d.join("models/box.obj"))));
        p.up();
        assert_eq!(p.dir(), d);
        p.cancel();
        assert_eq!(rx.try_recv(), Ok(None));
    }
}
