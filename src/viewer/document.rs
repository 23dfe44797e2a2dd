//! The document: the scene description being edited (the truth every panel edits), the file
//! it came from and is saved to, the undo history, the selection and the recovery file. It
//! knows nothing of rendering; the app sends what changed to the [`super::renderer`].

use super::app::Selection;
use super::history::History;
use crate::scene::SceneSource;
use crate::scene_desc::{CameraDesc, SceneDesc};
use std::path::PathBuf;
use std::time::Instant;

/// The edited scene and everything that belongs to it as a file.
pub struct Document {
    /// The editable truth.
    pub desc: SceneDesc,
    pub(super) source: SceneSource,
    /// The file the scene is saved to (`None` for the embedded default).
    pub scene_path: Option<PathBuf>,
    /// The description as last saved or loaded, for the unsaved-edits marker.
    pub(super) saved_desc: SceneDesc,
    /// The camera as loaded, for "reset camera".
    pub(super) home_camera: CameraDesc,
    pub(super) history: History,
    /// The state before the edit in progress (a drag), committed to history on release.
    pub(super) edit_before: Option<SceneDesc>,
    /// Set when undo/redo/recovery replaced the description this frame: not a new edit.
    pub(super) replaced: bool,
    pub(super) last_edit: Option<Instant>,
    pub selection: Selection,
    pub(super) recovery_dir: Option<PathBuf>,
    pub(super) recovery_offer: Option<(SceneDesc, PathBuf)>,
    pub(super) autosaved: Option<SceneDesc>,
    /// File > Open Recent, newest first (kept beside the recovery file; empty without one).
    pub recent: Vec<PathBuf>,
    /// Objects selected besides `selection`'s (Shift + click, Edit > Select All); they count
    /// only while `selection` is still `multi_primary`, so any other way of selecting ends a
    /// multiple selection.
    pub selected_also: Vec<usize>,
    pub(super) multi_primary: Selection,
}

impl Document {
    /// A document holding `desc`, read through `source`, not yet tied to a file.
    pub(super) fn new(
        desc: SceneDesc,
        source: SceneSource,
        recovery_dir: Option<PathBuf>,
        recent: Vec<PathBuf>,
    ) -> Self {
        let recovery_offer = recovery_dir.as_deref().and_then(super::tasks::read_recovery);
        Self {
            saved_desc: desc.clone(),
            home_camera: desc.camera.clone(),
            desc,
            source,
            scene_path: None,
            history: History::default(),
            edit_before: None,
            replaced: false,
            last_edit: None,
            selection: Selection::None,
            recovery_dir,
            recovery_offer,
            autosaved: None,
            recent,
            selected_also: Vec::new(),
            multi_primary: Selection::None,
        }
    }

    /// Whether the description differs from the file.
    pub fn is_dirty(&self) -> bool {
        self.desc != self.saved_desc
    }

    /// Drops a selection that no longer exists (after a delete, undo or reload).
    pub(super) fn clamp_selection(&mut self) {
        let ok = match self.selection {
            Selection::None => true,
            Selection::Object(i) => i < self.desc.objects.len(),
            Selection::Material(i) => i < self.desc.materials.len(),
            Selection::Light(i) => i < self.desc.lights.len(),
        };
        if !ok {
            self.selection = Selection::None;
        }
    }

    /// The selected objects, the primary (the inspector's) first.
    pub fn selected_objects(&self) -> Vec<usize> {
        let Selection::Object(i) = self.selection else {
            return Vec::new();
        };
        let mut v = vec![i];
        if self.multi_primary == self.selection {
            v.extend(self.selected_also.iter().filter(|&&j| j != i));
        }
        v.retain(|&j| j < self.desc.objects.len());
        v.dedup();
        v
    }

    /// Selects `objects` (the first is the primary); none selects nothing.
    pub fn select_objects(&mut self, objects: &[usize]) {
        self.selection = objects.first().map_or(Selection::None, |&i| Selection::Object(i));
        self.selected_also = objects.iter().skip(1).copied().collect();
        self.multi_primary = self.selection;
    }

    /// Shift + click: adds object `i` to the selection, or takes it out.
    pub fn toggle_selected(&mut self, i: usize) {
        let mut v = self.selected_objects();
        match v.iter().position(|&j| j == i) {
            Some(k) => {
                v.remove(k);
            }
            None => v.insert(0, i),
        }
        self.select_objects(&v);
    }

    /// Edit > Select All: every object.
    pub fn select_all(&mut self) {
        let all: Vec<usize> = (0..self.desc.objects.len()).collect();
        self.select_objects(&all);
    }
}
