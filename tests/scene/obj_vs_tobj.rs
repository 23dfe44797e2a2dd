//! Glint's OBJ reader against tobj on every shipped asset: the same triangles (as vertex
//! position triples with their texture coordinates, after fan triangulation), the same file
//! normals, and the same material names. Glint reads OBJ with its own streaming parser (for line-numbered errors, memory
//! limits checked while reading, and no panics on malformed MTL); tobj, the reference reader
//! of the Rust ecosystem, is the oracle that proves it reads real files the same way.

use glint::scene::obj::load_obj_file;
use std::path::Path;

/// Per corner: position bits and texture-coordinate bits (u32::MAX where there are none).
type Tri = [[u32; 5]; 3];

const NO_UV: [u32; 2] = [u32::MAX; 2];

fn corner(p: [f32; 3], uv: [u32; 2]) -> [u32; 5] {
    let p = p.map(f32::to_bits);
    [p[0], p[1], p[2], uv[0], uv[1]]
}

fn ours(path: &Path) -> (Vec<Tri>, usize, Vec<String>) {
    let m = load_obj_file(path).unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
    let mut tris: Vec<Tri> = m
        .triangles
        .iter()
        .zip(&m.texcoord_indices)
        .map(|(t, ti)| {
            std::array::from_fn(|k| {
                let uv = ti.map_or(NO_UV, |ti| m.texcoords[ti[k] as usize].to_array().map(f32::to_bits));
                corner(m.positions[t[k] as usize].to_array(), uv)
            })
        })
        .collect();
    tris.sort_unstable();
    let with_normals = m.normal_indices.iter().filter(|n| n.is_some()).count();
    let mut names: Vec<String> = m.materials.iter().map(|d| d.name.clone()).collect();
    names.sort();
    (tris, with_normals, names)
}

fn reference(path: &Path) -> (Vec<Tri>, usize, Vec<String>) {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, materials) = tobj::load_obj(path, &opts).expect("tobj reads the asset");
    let mut tris = Vec::new();
    let mut with_normals = 0;
    for m in &models {
        let (p, uv) = (&m.mesh.positions, &m.mesh.texcoords);
        let has_uv = m.mesh.texcoord_indices.len() == m.mesh.indices.len() && !uv.is_empty();
        let at = |k: usize| {
            let i = m.mesh.indices[k] as usize;
            let t = if has_uv {
                let j = m.mesh.texcoord_indices[k] as usize;
                [uv[2 * j].to_bits(), uv[2 * j + 1].to_bits()]
            } else {
                NO_UV
            };
            corner([p[3 * i], p[3 * i + 1], p[3 * i + 2]], t)
        };
        for k in (0..m.mesh.indices.len()).step_by(3) {
            tris.push([at(k), at(k + 1), at(k + 2)]);
        }
        if m.mesh.normal_indices.len() == m.mesh.indices.len() && !m.mesh.normals.is_empty() {
            with_normals += m.mesh.indices.len() / 3;
        }
    }
    tris.sort_unstable();
    let mut names: Vec<String> = materials
        .map(|v| v.into_iter().map(|m| m.name).collect())
        .unwrap_or_default();
    names.sort();
    (tris, with_normals, names)
}

#[test]
fn shipped_assets_read_the_same_as_tobj() {
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let mut checked = 0;
    for entry in std::fs::read_dir(&assets).expect("assets folder") {
        let path = entry.expect("entry").path();
        if path.extension().and_then(|e| e.to_str()) != Some("obj") {
            continue;
        }
        let (a, an, amat) = ours(&path);
        let (b, bn, bmat) = reference(&path);
        assert_eq!(a.len(), b.len(), "{}: triangle count", path.display());
        assert!(
            a == b,
            "{}: triangles or texture coordinates differ from tobj's",
            path.display()
        );
        assert_eq!(an, bn, "{}: triangles with file normals", path.display());
        assert_eq!(amat, bmat, "{}: material names", path.display());
        eprintln!("{}: {} triangles identical to tobj", path.display(), a.len());
        checked += 1;
    }
    assert!(checked >= 4, "expected the shipped OBJ assets, found {checked}");
}
