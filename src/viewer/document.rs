//! The document: the scene description being edited (the truth every panel edits), the file
//! it came from and is saved to, the undo history, the selection and the recovery file. It
//! knows nothing of rendering; the app sends what changed to the [`super::renderer`].
//!
//! The description is changed only through [`Document::edit`], which names the part an edit
//! may touch ([`Edit`]: the camera, one material, one light, one object, ...). The document
//! keeps a copy of that part alone, and records the edit if the part changed; the frame loop
//! takes the recorded edits ([`Document::take_edits`]) instead of comparing the whole
//! description with a copy of itself, and hands them to the build thread: camera edits alone
//! move the camera of the last built scene, any other edit is a (cached) build. A file
//! opened, an undo or a recovery replaces the whole description ([`Document::replace`]).

use super::app::Selection;
use super::history::History;
use crate::scene::{EditRevisions, SceneSource};
use crate::scene_desc::{CameraDesc, EnvironmentDesc, LightDesc, MaterialDesc, ObjectDesc, RenderDesc, SceneDesc};
use std::path::PathBuf;
use std::time::Instant;

/// The edited scene and everything that belongs to it as a file.
pub struct Document {
    /// The editable truth: read with [`Document::desc`], changed through [`Document::edit`].
    desc: SceneDesc,
    /// The edits since the frame loop last took them ([`Document::take_edits`]).
    edits: Vec<Edit>,
    /// The materials' and lights' edit counters, and the next counter value.
    revisions: EditRevisions,
    next_revision: u64,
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
        let mut doc = Self {
            saved_desc: desc.clone(),
            home_camera: desc.camera.clone(),
            desc,
            edits: Vec::new(),
            revisions: EditRevisions::default(),
            next_revision: 0,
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
        };
        doc.recount_all();
        doc
    }

    /// The description being edited.
    pub fn desc(&self) -> &SceneDesc {
        &self.desc
    }

    /// The edit counters of the description's materials and lights, for the scenes built
    /// from it ([`crate::scene::Scene::revisions`]).
    pub fn revisions(&self) -> &EditRevisions {
        &self.revisions
    }

    /// Moves the counter of the material or light `edit` changed; an edit of the structure
    /// may have moved or changed any entry, so it moves every counter.
    fn count(&mut self, edit: Edit) {
        self.next_revision += 1;
        let next = self.next_revision;
        let counter = match edit {
            Edit::Material(i) => self.revisions.materials.get_mut(i),
            Edit::Light(i) => self.revisions.lights.get_mut(i),
            Edit::Structure => return self.recount_all(),
            Edit::Camera | Edit::Render | Edit::Exposure | Edit::Environment | Edit::Object(_) => None,
        };
        if let Some(r) = counter {
            *r = next;
        }
    }

    /// A new counter for every material and light (a new description).
    fn recount_all(&mut self) {
        self.next_revision += 1;
        let next = self.next_revision;
        self.revisions.materials = vec![next; self.desc.materials.len()];
        self.revisions.lights = vec![next; self.desc.lights.len()];
    }

    /// Runs `f` on the description as an edit of `scope`: if the part `scope` names changed,
    /// the edit is recorded (as [`Edit::Exposure`] when a render-settings edit changed the
    /// exposure alone) and, at the first edit of a gesture, the description as it was is kept
    /// for undo. `f` must change nothing outside that part (a debug build checks it): the
    /// part's edit counter is the only one moved, and the re-shading cache trusts the others.
    pub(super) fn edit<R>(&mut self, scope: Edit, f: impl FnOnce(&mut SceneDesc) -> R) -> R {
        let before = Part::of(&self.desc, scope);
        #[cfg(debug_assertions)]
        let whole = self.desc.clone();
        let out = f(&mut self.desc);
        if let Some(edit) = before.changed(&self.desc, scope) {
            if self.edit_before.is_none() {
                let mut was = self.desc.clone();
                before.restore(&mut was);
                self.edit_before = Some(was);
            }
            if !self.edits.contains(&edit) {
                self.edits.push(edit);
            }
            self.count(edit);
            self.last_edit = Some(Instant::now());
        }
        #[cfg(debug_assertions)]
        {
            let mut outside = self.desc.clone();
            Part::of(&whole, scope).restore(&mut outside);
            debug_assert!(
                outside == whole,
                "an edit of {scope:?} changed another part of the scene"
            );
        }
        out
    }

    /// [`Document::edit`] of object `i` alone (None if there is no such object).
    pub(super) fn edit_object<R>(&mut self, i: usize, f: impl FnOnce(&mut ObjectDesc) -> R) -> Option<R> {
        self.edit(Edit::Object(i), |d| d.objects.get_mut(i).map(f))
    }

    /// [`Document::edit`] of material `i` alone.
    pub(super) fn edit_material<R>(&mut self, i: usize, f: impl FnOnce(&mut MaterialDesc) -> R) -> Option<R> {
        self.edit(Edit::Material(i), |d| d.materials.get_mut(i).map(f))
    }

    /// [`Document::edit`] of light `i` alone.
    pub(super) fn edit_light<R>(&mut self, i: usize, f: impl FnOnce(&mut LightDesc) -> R) -> Option<R> {
        self.edit(Edit::Light(i), |d| d.lights.get_mut(i).map(f))
    }

    /// Replaces the whole description (a file opened, an undo, a recovery): not an edit, so
    /// nothing is recorded for undo.
    pub(super) fn replace(&mut self, desc: SceneDesc) {
        self.desc = desc;
        self.replaced = true;
        self.edits.clear();
        self.recount_all();
    }

    /// Steps back to the previous state in the history; whether there was one.
    pub(super) fn undo(&mut self) -> bool {
        let prev = self.history.undo(&self.desc);
        prev.map(|d| self.replace(d)).is_some()
    }

    /// Steps forward again after an undo; whether there was a step.
    pub(super) fn redo(&mut self) -> bool {
        let next = self.history.redo(&self.desc);
        next.map(|d| self.replace(d)).is_some()
    }

    /// Takes `desc`, saved to a new folder with its relative paths made absolute (the same
    /// files): neither an edit nor a replacement, so the edits of this frame still go out.
    /// The texture paths' text changed, so every counter moves (the next render compares
    /// every material once, which is cheap, rather than trust paths that were rewritten).
    pub(super) fn saved_as(&mut self, desc: SceneDesc) {
        self.desc = desc;
        self.recount_all();
    }

    /// The edits since the last call, each once.
    pub(super) fn take_edits(&mut self) -> Vec<Edit> {
        std::mem::take(&mut self.edits)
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

/// The part of the description one edit touches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Edit {
    Camera,
    /// `[render]` settings other than the exposure.
    Render,
    /// The exposure alone: the image is re-resolved, nothing is rebuilt or re-traced.
    Exposure,
    Environment,
    Material(usize),
    Light(usize),
    /// One object's keys (transform, material, shading, visibility).
    Object(usize),
    /// Objects, materials or lights added or removed, a material renamed (its objects follow),
    /// or several parts at once.
    Structure,
}

impl Edit {
    /// Whether the edit changes the image only through the camera.
    pub fn is_camera(&self) -> bool {
        *self == Edit::Camera
    }
}

/// The part [`Edit`] names, as it was before the edit.
enum Part {
    Camera(CameraDesc),
    Render(RenderDesc),
    Environment(Option<EnvironmentDesc>),
    Material(usize, Option<MaterialDesc>),
    Light(usize, Option<LightDesc>),
    Object(usize, Option<ObjectDesc>),
    Whole(Box<SceneDesc>),
}

impl Part {
    fn of(d: &SceneDesc, scope: Edit) -> Part {
        match scope {
            Edit::Camera => Part::Camera(d.camera.clone()),
            Edit::Render | Edit::Exposure => Part::Render(d.render.clone()),
            Edit::Environment => Part::Environment(d.environment.clone()),
            Edit::Material(i) => Part::Material(i, d.materials.get(i).cloned()),
            Edit::Light(i) => Part::Light(i, d.lights.get(i).cloned()),
            Edit::Object(i) => Part::Object(i, d.objects.get(i).cloned()),
            Edit::Structure => Part::Whole(Box::new(d.clone())),
        }
    }

    /// The edit that turned this part into `d`'s, if it changed.
    fn changed(&self, d: &SceneDesc, scope: Edit) -> Option<Edit> {
        let same = match self {
            Part::Camera(c) => *c == d.camera,
            Part::Render(r) => {
                if *r != d.render
                    && *r
                        == (RenderDesc {
                            exposure_ev: r.exposure_ev,
                            ..d.render.clone()
                        })
                {
                    return Some(Edit::Exposure);
                }
                *r == d.render
            }
            Part::Environment(e) => *e == d.environment,
            Part::Material(i, m) => m.as_ref() == d.materials.get(*i),
            Part::Light(i, l) => l.as_ref() == d.lights.get(*i),
            Part::Object(i, o) => o.as_ref() == d.objects.get(*i),
            Part::Whole(w) => **w == *d,
        };
        match (same, scope) {
            (true, _) => None,
            (false, Edit::Exposure) => Some(Edit::Render),
            (false, s) => Some(s),
        }
    }

    /// Puts this part back into `d`.
    fn restore(self, d: &mut SceneDesc) {
        match self {
            Part::Camera(c) => d.camera = c,
            Part::Render(r) => d.render = r,
            Part::Environment(e) => d.environment = e,
            Part::Material(i, Some(m)) => put(&mut d.materials, i, m),
            Part::Light(i, Some(l)) => put(&mut d.lights, i, l),
            Part::Object(i, Some(o)) => put(&mut d.objects, i, o),
            Part::Material(_, None) | Part::Light(_, None) | Part::Object(_, None) => {}
            Part::Whole(w) => *d = *w,
        }
    }
}

/// Sets `list[i]` if it exists (an edit of one entry never adds or removes entries).
fn put<T>(list: &mut [T], i: usize, value: T) {
    if let Some(slot) = list.get_mut(i) {
        *slot = value;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::assets::{DEFAULT_SCENE, DEFAULT_SCENE_NAME};
    use crate::scene_desc::parse_scene_str;
    use std::path::Path;

    fn document() -> Document {
        let path = Path::new(DEFAULT_SCENE_NAME);
        let desc = parse_scene_str(DEFAULT_SCENE, path).expect("default scene");
        Document::new(desc, SceneSource::for_file(path, None), None, Vec::new())
    }

    #[test]
    fn an_edit_records_the_part_it_changed_once() {
        let mut doc = document();
        let before = doc.desc().clone();
        doc.edit_material(0, |m| m.albedo = [0.1, 0.2, 0.3]);
        doc.edit_material(0, |m| m.albedo = [0.2, 0.2, 0.3]);
        doc.edit(Edit::Camera, |d| d.camera.vfov_deg += 1.0);
        assert_eq!(doc.take_edits(), vec![Edit::Material(0), Edit::Camera]);
        assert!(doc.take_edits().is_empty(), "taken once");
        // The gesture's undo state is the description before its first edit.
        assert_eq!(doc.edit_before.as_ref(), Some(&before));
        assert!(doc.is_dirty());
    }

    #[test]
    fn an_edit_that_changes_nothing_records_nothing() {
        let mut doc = document();
        doc.edit_light(0, |l| {
            let same = l.clone();
            *l = same;
        });
        doc.edit(Edit::Structure, |_| {});
        assert!(
            doc.edit_object(99, |o| o.visible = Some(false)).is_none(),
            "no such object"
        );
        assert!(doc.take_edits().is_empty());
        assert!(doc.edit_before.is_none());
        assert!(!doc.is_dirty());
    }

    #[test]
    fn the_exposure_alone_is_a_display_edit() {
        let mut doc = document();
        doc.edit(Edit::Render, |d| d.render.exposure_ev += 1.0);
        assert_eq!(doc.take_edits(), vec![Edit::Exposure]);
        doc.edit(Edit::Render, |d| {
            d.render.exposure_ev += 1.0;
            d.render.spp += 1;
        });
        assert_eq!(doc.take_edits(), vec![Edit::Render]);
    }

    #[test]
    fn replacing_is_not_an_edit_and_undo_restores_the_part() {
        let mut doc = document();
        let original = doc.desc().clone();
        doc.edit_object(1, |o| o.visible = Some(false));
        let edited = doc.desc().clone();
        let before = doc.edit_before.take().expect("undo state");
        doc.history.push(before);
        assert!(doc.undo());
        assert_eq!(*doc.desc(), original);
        assert!(doc.take_edits().is_empty(), "an undo is a replacement");
        assert!(doc.redo());
        assert_eq!(*doc.desc(), edited);
    }

    /// The counters the re-shading cache reads: an edit of material or light `i` moves its
    /// counter alone, an edit that changes nothing moves none, a structure edit or a
    /// replacement moves every one, and no counter returns to an earlier value.
    #[test]
    fn edits_move_the_counters_of_what_they_changed() {
        let mut doc = document();
        let r0 = doc.revisions().clone();
        assert_eq!(r0.materials.len(), doc.desc().materials.len());
        assert_eq!(r0.lights.len(), doc.desc().lights.len());
        doc.edit(Edit::Camera, |d| d.camera.vfov_deg += 1.0);
        doc.edit_object(0, |o| o.visible = Some(false));
        doc.edit_material(1, |m| m.albedo[0] += 0.0);
        assert_eq!(*doc.revisions(), r0, "no material or light changed");
        doc.edit_material(1, |m| m.albedo = [0.1, 0.2, 0.3]);
        doc.edit_light(0, |l| l.intensity += 1.0);
        let r1 = doc.revisions().clone();
        for (i, (a, b)) in r0.materials.iter().zip(&r1.materials).enumerate() {
            assert_eq!(a != b, i == 1, "material {i}");
        }
        for (i, (a, b)) in r0.lights.iter().zip(&r1.lights).enumerate() {
            assert_eq!(a != b, i == 0, "light {i}");
        }
        doc.edit(Edit::Structure, |d| d.materials.swap(0, 1));
        let r2 = doc.revisions().clone();
        let all_moved = |a: &EditRevisions, b: &EditRevisions| {
            a.materials.iter().zip(&b.materials).all(|(x, y)| y > x)
                && a.lights.iter().zip(&b.lights).all(|(x, y)| y > x)
        };
        assert!(all_moved(&r1, &r2), "a structure edit moves every counter");
        let desc = doc.desc().clone();
        doc.replace(desc);
        assert!(all_moved(&r2, doc.revisions()), "so does a replacement");
    }

    #[test]
    #[cfg(debug_assertions)]
    #[should_panic(expected = "changed another part")]
    fn an_edit_outside_its_part_is_caught() {
        let mut doc = document();
        doc.edit(Edit::Camera, |d| d.render.spp += 1);
    }
}
