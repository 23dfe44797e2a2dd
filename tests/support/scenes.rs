//! Helpers shared by the core tests: scenes from TOML text, renders, scratch folders.

use glam::Vec3;
use glint::scene::Scene;
use glint::tracer::render::{RenderOptions, render_image};
use std::path::{Path, PathBuf};

/// The repository root (tests run with the package root as cwd, but don't rely on it).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A scratch folder under target/ for files a test writes.
pub fn scratch(name: &str) -> PathBuf {
    let dir = root().join("target").join("test-scratch").join(name);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// Builds a scene from TOML text, resolving relative paths against `base_dir`.
pub fn scene_from(text: &str, base_dir: &Path) -> Scene {
    Scene::from_toml_str(text, &base_dir.join("inline.toml"), base_dir).unwrap_or_else(|e| panic!("{e}"))
}

/// Renders with default options and returns the linear image.
pub fn render(scene: &Scene, threads: usize) -> Vec<Vec3> {
    let opts = RenderOptions {
        threads,
        ..Default::default()
    };
    render_image(scene, &opts, &|_| {}).film.linear_image()
}

/// Writes an OBJ with the given vertices and faces (1-based indices in `faces`).
pub fn write_obj(path: &Path, vertices: &[Vec3], normals: &[Vec3], faces: &[Face]) {
    let mut s = String::new();
    for v in vertices {
        s += &format!("v {} {} {}\n", v.x, v.y, v.z);
    }
    for n in normals {
        s += &format!("vn {} {} {}\n", n.x, n.y, n.z);
    }
    for f in faces {
        s += "f";
        for (v, n) in f {
            match n {
                Some(n) => s += &format!(" {v}//{n}"),
                None => s += &format!(" {v}"),
            }
        }
        s += "\n";
    }
    // Tests run in parallel and may write the same file: write a sibling, then rename, so a
    // reader never sees a half-written OBJ.
    let tmp = path.with_extension(format!("{:?}.tmp", std::thread::current().id()).replace(['(', ')'], ""));
    std::fs::write(&tmp, s).expect("write obj");
    std::fs::rename(&tmp, path).expect("rename obj");
}

/// A UV sphere of radius 1 with `rings` latitude bands and `segments` longitude slices,
/// as triangles (no normals in the file).
/// An OBJ face: 1-based vertex indices, each with an optional 1-based normal index.
pub type Face = Vec<(usize, Option<usize>)>;

pub fn uv_sphere(rings: usize, segments: usize) -> (Vec<Vec3>, Vec<Face>) {
    let mut v = vec![Vec3::Y];
    for r in 1..rings {
        let th = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let ph = std::f32::consts::TAU * s as f32 / segments as f32;
            v.push(Vec3::new(th.sin() * ph.cos(), th.cos(), -th.sin() * ph.sin()));
        }
    }
    v.push(Vec3::NEG_Y);
    let idx = |r: usize, s: usize| 2 + (r - 1) * segments + (s % segments);
    let bottom = v.len();
    let mut f = Vec::new();
    for s in 0..segments {
        f.push(vec![(1, None), (idx(1, s), None), (idx(1, s + 1), None)]);
        f.push(vec![
            (bottom, None),
            (idx(rings - 1, s + 1), None),
            (idx(rings - 1, s), None),
        ]);
    }
    for r in 1..rings - 1 {
        for s in 0..segments {
            f.push(vec![
                (idx(r, s), None),
                (idx(r + 1, s), None),
                (idx(r + 1, s + 1), None),
            ]);
            f.push(vec![
                (idx(r, s), None),
                (idx(r + 1, s + 1), None),
                (idx(r, s + 1), None),
            ]);
        }
    }
    (v, f)
}

/// A deterministic stream of floats in [0, 1) (xorshift64 from `seed`, 24 bits a value): for
/// tests that cast many random rays.
pub fn uniform_floats(seed: u64) -> impl FnMut() -> f32 {
    let mut state = seed;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    }
}
