//! Acceptance tests through the public API: closed-form radiance, shading modes, OBJ/MTL
//! loading, the path integrator's identities, transforms, determinism and golden images of
//! the shipped scenes.

mod closed_form;
mod determinism;
mod golden;
mod instancing;
mod obj_mtl;
mod path;
mod shading_modes;
mod support;
mod transforms;
