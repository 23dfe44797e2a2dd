//! Undo and redo of scene edits: whole-description snapshots (a description is a few KB),
//! with a continuous edit (a slider drag, a camera orbit) coalesced into one step.

use crate::scene_desc::SceneDesc;

/// Steps kept; older ones are forgotten.
const MAX_STEPS: usize = 256;

#[derive(Default)]
pub struct History {
    undo: Vec<SceneDesc>,
    redo: Vec<SceneDesc>,
}

impl History {
    /// Records `before` as the state to return to, forgetting the redo branch.
    pub fn push(&mut self, before: SceneDesc) {
        if self.undo.last() == Some(&before) {
            return;
        }
        self.undo.push(before);
        if self.undo.len() > MAX_STEPS {
            self.undo.remove(0);
        }
        self.redo.clear();
    }

    /// The state before the last edit; `current` goes onto the redo stack.
    pub fn undo(&mut self, current: &SceneDesc) -> Option<SceneDesc> {
        let prev = self.undo.pop()?;
        self.redo.push(current.clone());
        Some(prev)
    }

    pub fn redo(&mut self, current: &SceneDesc) -> Option<SceneDesc> {
        let next = self.redo.pop()?;
        self.undo.push(current.clone());
        Some(next)
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    pub fn clear(&mut self) {
        self.undo.clear();
        self.redo.clear();
    }
}
