//! The viewer (the egui app) in one test binary, by what it exercises: `ui` (interaction
//! through egui_kittest: menus, shortcuts, dialogs and the file picker, the viewport's size,
//! gizmos, selection, edits and their renders), `compare` (snapshot A, references, the
//! statistics panel), `texture` (textures picked and dropped), `ray_tree` (the inspector) and
//! `snapshot` (the whole UI through wgpu on Mesa lavapipe). Run one part with a filter, e.g.
//! `cargo test --test viewer ui::`.
#![cfg(feature = "gui")]

#[path = "../support/mod.rs"]
mod support;

mod compare;
mod ray_tree;
mod snapshot;
mod texture;
mod ui;
