//! Property-based fuzzing of the glTF reader (proptest): raw byte edits of a valid `.gltf`
//! (JSON with a base64 buffer) and of a valid `.glb`, and edits of the GLB's numbers (chunk
//! lengths, offsets, counts) written as little-endian words. No input may panic, and a loaded
//! model must be well-formed: every instance names a mesh, every triangle index a vertex,
//! every normal, texture coordinate and material index an entry.
//!
//! Default run: a few thousand inputs. Long run:
//! `GLINT_FUZZ_CASES=200000 cargo test --release --test robustness fuzz_gltf:: -- --nocapture`.

use crate::support::{fuzz_runner, mutate};

use glint::scene::gltf::{GltfModel, load_gltf_bytes};
use glint::scene::obj::ObjLimits;
use proptest::prelude::*;
use std::path::Path;

const GLTF: &str = include_str!("../hostile/gltf/valid_triangle.gltf");
const GLB: &[u8] = include_bytes!("../hostile/gltf/valid_triangle.glb");

/// Small limits, so a mutated count cannot make a case slow.
const LIMITS: ObjLimits = ObjLimits {
    max_triangles: 10_000,
    max_vertices: 10_000,
    max_line_bytes: 1 << 20,
};

fn check(model: &GltfModel) -> Result<(), TestCaseError> {
    for inst in &model.instances {
        prop_assert!(inst.mesh < model.meshes.len());
    }
    for m in &model.meshes {
        let n = m.triangles.len();
        prop_assert_eq!(m.normal_indices.len(), n);
        prop_assert_eq!(m.triangle_material.len(), n);
        prop_assert!(m.texcoord_indices.is_empty() || m.texcoord_indices.len() == n);
        for (t, tri) in m.triangles.iter().enumerate() {
            prop_assert!(tri.iter().all(|&i| (i as usize) < m.positions.len()));
            if let Some(k) = m.normal_indices[t] {
                prop_assert!(k.iter().all(|&i| (i as usize) < m.normals.len()));
            }
            if let Some(Some(k)) = m.texcoord_indices.get(t) {
                prop_assert!(k.iter().all(|&i| (i as usize) < m.texcoords.len()));
            }
            if let Some(k) = m.triangle_material[t] {
                prop_assert!((k as usize) < model.materials.len());
            }
        }
    }
    Ok(())
}

fn load(bytes: &[u8]) -> Result<(), TestCaseError> {
    match load_gltf_bytes(bytes, Path::new(""), "fuzz", &LIMITS) {
        Ok(model) => check(&model),
        Err(e) => {
            prop_assert!(!e.message.is_empty());
            Ok(())
        }
    }
}

#[test]
fn mutated_gltf_json_never_panics() {
    let byte = prop_oneof![any::<u8>(), Just(b'9'), Just(b'-'), Just(b'"'), Just(b','), Just(b'}')];
    fuzz_runner::run(
        "glTF JSON (raw byte mutations)",
        mutate::mutations(GLTF, byte.boxed(), 8),
        1500,
        |bytes| load(&bytes),
    );
}

#[test]
fn mutated_glb_never_panics() {
    // Overwrite one little-endian word (a chunk length, a JSON digit run, the BIN data) with
    // a small, large or random value, then 0-3 raw byte edits.
    let word = prop_oneof![0u32..64, Just(u32::MAX), Just(0x8000_0000), any::<u32>()];
    let edits = proptest::collection::vec((0..GLB.len(), any::<u8>()), 0..4);
    let cut = prop_oneof![3 => Just(GLB.len()), 1 => 0..GLB.len() + 1];
    let strategy = (0..GLB.len() / 4, word, edits, cut).prop_map(|(w, v, edits, cut)| {
        let mut b = GLB.to_vec();
        b[4 * w..4 * w + 4].copy_from_slice(&v.to_le_bytes());
        for (at, x) in edits {
            b[at] = x;
        }
        b.truncate(cut);
        b
    });
    fuzz_runner::run("GLB (word and byte edits, truncations)", strategy, 1500, |bytes| {
        load(&bytes)
    });
}

#[test]
fn the_unmutated_files_load() {
    for bytes in [GLTF.as_bytes(), GLB] {
        let model = load_gltf_bytes(bytes, Path::new(""), "base", &LIMITS).expect("valid");
        assert_eq!(model.meshes[0].triangles.len(), 1);
    }
}
