//! The scene layer through the public API, in one test binary: `gltf` (glTF import),
//! `obj_mtl` (OBJ and MTL loading), `obj_vs_tobj` (Glint's OBJ reader against tobj),
//! `textures` (image textures against an independent lookup), `transforms` (object
//! transforms), `instancing` (shared meshes, two-level BVHs, camera-only rebuilds) and
//! `packets` (rays traced a packet at a time against each ray alone). Run one
//! part with a filter, e.g. `cargo test --test scene gltf::`.

#[path = "../support/mod.rs"]
mod support;

mod gltf;
mod instancing;
mod obj_mtl;
mod obj_vs_tobj;
mod packets;
mod textures;
mod transforms;
