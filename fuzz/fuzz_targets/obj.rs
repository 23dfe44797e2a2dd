//! OBJ bytes (with a fixed MTL for any `mtllib`) and MTL bytes through the loader; a loaded
//! mesh must be well-formed. Any panic is a bug.

#![no_main]

use glint::scene::obj::{load_obj_bytes, parse_mtl};
use libfuzzer_sys::fuzz_target;

const MTL: &[u8] = b"newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\nKs 0.5 0.5 0.5\n";

fuzz_target!(|data: &[u8]| {
    let _ = parse_mtl(data, "fuzz.mtl");
    let Ok(m) = load_obj_bytes(data, &|_| Some(MTL.to_vec())) else {
        return;
    };
    assert_eq!(m.normal_indices.len(), m.triangles.len());
    assert_eq!(m.triangle_material.len(), m.triangles.len());
    for (t, tri) in m.triangles.iter().enumerate() {
        assert!(tri.iter().all(|&i| m.positions[i as usize].is_finite()));
        if let Some(n) = m.normal_indices[t] {
            assert!(n.iter().all(|&i| (i as usize) < m.normals.len()));
        }
        if let Some(k) = m.triangle_material[t] {
            assert!((k as usize) < m.materials.len());
        }
    }
});
