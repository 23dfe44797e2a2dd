//! Property-based fuzzing of the OBJ/MTL loader (proptest):
//! - structure-aware: generated OBJ files (vertices with NaN/Inf, faces of 1..8 corners with
//!   positive, negative, zero and out-of-range indices, normals, texture coordinates,
//!   groups, materials, lines, points, comments, CRLF). An independent model of the OBJ
//!   rules predicts each file's outcome: the first bad index's line, or the exact triangles
//!   (positions, normals, materials) the loader must produce;
//! - raw: random byte edits of a valid OBJ; no panic, and a loaded mesh is well-formed and
//!   renders through the scene builder with every pixel finite.
//!
//! Default run: a few thousand inputs. Long run:
//! `GLINT_FUZZ_CASES=200000 cargo test --release --test robustness fuzz_obj:: -- --nocapture`.

use crate::support::{fuzz_runner, mutate};

use glam::Vec3;
use glint::scene::obj::{ObjMesh, load_obj_bytes};
use glint::scene::{SceneBuilder, SceneSource};
use glint::scene_desc::parse_scene_str;
use glint::tracer::render::{RenderOptions, render_image};
use proptest::prelude::*;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

/// Outcome counts, printed to show every branch is reached.
static COUNTS: [AtomicUsize; 3] = [AtomicUsize::new(0), AtomicUsize::new(0), AtomicUsize::new(0)];

fn take_counts() -> [usize; 3] {
    [0, 1, 2].map(|i| COUNTS[i].swap(0, Relaxed))
}

const MTL: &[u8] = b"newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\nKs 0.5 0.5 0.5\n";

fn read_mtl(p: &Path) -> Option<Vec<u8>> {
    (p == Path::new("m.mtl")).then(|| MTL.to_vec())
}

/// One OBJ statement.
#[derive(Clone, Debug)]
enum Line {
    V([f32; 3]),
    Vn([f32; 3]),
    Vt,
    /// Corners: (vertex, texture coordinate, normal) indices as written.
    F(Vec<(i64, Option<i64>, Option<i64>)>),
    L(Vec<i64>),
    P(i64),
    Group(&'static str),
    Usemtl(&'static str),
    Mtllib(&'static str),
    Comment,
    Blank,
}

fn coord() -> impl Strategy<Value = f32> {
    prop_oneof![
        20 => -2.0f32..2.0,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => Just(1e30f32),
    ]
}

/// Generated indices are codes, resolved against the counts at their line by [`resolve_codes`]
/// so that most are valid: `VALID + k` is "the k-th existing element, 1-based", `-VALID - k`
/// "k back, relative"; anything else (0, beyond the end) is written as is and is invalid.
const VALID: i64 = 1 << 40;

fn index() -> impl Strategy<Value = i64> {
    prop_oneof![
        120 => (0i64..64).prop_map(|k| VALID + k),
        60 => (0i64..64).prop_map(|k| -VALID - k),
        1 => Just(0i64),
        1 => 1000i64..2000,
        1 => Just(-1000i64),
    ]
}

/// Replaces index codes by concrete OBJ indices, given the counts so far; an optional
/// texture or normal index that could only be invalid (none defined yet) is dropped.
fn resolve_codes(lines: &mut [Line]) {
    let (mut v, mut vt, mut vn) = (0i64, 0i64, 0i64);
    let concrete = |code: i64, n: i64| -> Option<i64> {
        if code >= VALID {
            (n > 0).then(|| 1 + (code - VALID) % n)
        } else if code <= -VALID {
            (n > 0).then(|| -1 - (-code - VALID) % n)
        } else {
            Some(code)
        }
    };
    for l in lines.iter_mut() {
        match l {
            Line::V(_) => v += 1,
            Line::Vt => vt += 1,
            Line::Vn(_) => vn += 1,
            Line::F(corners) => {
                for c in corners.iter_mut() {
                    // With no vertex yet, a "valid" code still has to be written: 1 (invalid).
                    c.0 = concrete(c.0, v).unwrap_or(1);
                    c.1 = c.1.and_then(|t| concrete(t, vt));
                    c.2 = c.2.and_then(|n| concrete(n, vn));
                }
            }
            Line::L(ix) => ix.iter_mut().for_each(|i| *i = concrete(*i, v).unwrap_or(1)),
            Line::P(i) => *i = concrete(*i, v).unwrap_or(1),
            _ => {}
        }
    }
}

fn line() -> impl Strategy<Value = Line> {
    let corner = (
        index(),
        proptest::option::weighted(0.2, index()),
        proptest::option::weighted(0.3, index()),
    );
    prop_oneof![
        10 => [coord(), coord(), coord()].prop_map(Line::V),
        2 => [coord(), coord(), coord()].prop_map(Line::Vn),
        1 => Just(Line::Vt),
        10 => proptest::collection::vec(corner, 1..9).prop_map(Line::F),
        1 => proptest::collection::vec(index(), 2..4).prop_map(Line::L),
        1 => index().prop_map(Line::P),
        1 => proptest::sample::select(&["o body", "g", "g left right", "s 1", "s off"][..]).prop_map(Line::Group),
        1 => proptest::sample::select(&["red", "blue", "nope"][..]).prop_map(Line::Usemtl),
        1 => proptest::sample::select(&["m.mtl", "missing.mtl"][..]).prop_map(Line::Mtllib),
        1 => Just(Line::Comment),
        1 => Just(Line::Blank),
    ]
}

fn emit(lines: &[Line], crlf: bool) -> String {
    let mut s = String::new();
    let fmt_f = |f: f32| {
        if f.is_nan() { "nan".to_string() } else { format!("{f}") }
    };
    for l in lines {
        match l {
            Line::V(p) => s.push_str(&format!("v {} {} {}", fmt_f(p[0]), fmt_f(p[1]), fmt_f(p[2]))),
            Line::Vn(n) => s.push_str(&format!("vn {} {} {}", fmt_f(n[0]), fmt_f(n[1]), fmt_f(n[2]))),
            Line::Vt => s.push_str("vt 0.5 0.5"),
            Line::F(c) => {
                s.push('f');
                for (v, t, n) in c {
                    s.push_str(&match (t, n) {
                        (None, None) => format!(" {v}"),
                        (Some(t), None) => format!(" {v}/{t}"),
                        (None, Some(n)) => format!(" {v}//{n}"),
                        (Some(t), Some(n)) => format!(" {v}/{t}/{n}"),
                    });
                }
            }
            Line::L(v) => s.push_str(&format!(
                "l {}",
                v.iter().map(i64::to_string).collect::<Vec<_>>().join(" ")
            )),
            Line::P(v) => s.push_str(&format!("p {v}")),
            Line::Group(g) => s.push_str(g),
            Line::Usemtl(m) => s.push_str(&format!("usemtl {m}")),
            Line::Mtllib(m) => s.push_str(&format!("mtllib {m}")),
            Line::Comment => s.push_str("# f 0 0 0 (a comment, not a face)"),
            Line::Blank => {}
        }
        s.push_str(if crlf { "\r\n" } else { "\n" });
    }
    s
}

/// What the OBJ rules say a file must give.
#[derive(Debug, PartialEq)]
enum Expected {
    /// An error on this line (1-based).
    ErrorAt(usize),
    /// Nothing to render (no triangle survived).
    Nothing,
    /// These triangles: corner positions, corner normals (when every corner has one), and
    /// the material name.
    Triangles(Vec<Triangle>),
}

/// A triangle's corner positions, corner normals and material name.
type Triangle = ([Vec3; 3], Option<[Vec3; 3]>, Option<&'static str>);

/// An independent model of the OBJ rules (indices resolved against the counts so far;
/// negative ones relative; fan triangulation; non-finite triangles dropped).
fn model(lines: &[Line]) -> Expected {
    let (mut v, mut vn, mut vt) = (Vec::<Vec3>::new(), Vec::<Vec3>::new(), 0usize);
    let mut libs_loaded = false;
    let mut material: Option<&'static str> = None;
    let mut tris = Vec::new();
    let resolve = |i: i64, n: usize| -> Option<usize> {
        let r = if i > 0 { i - 1 } else { n as i64 + i };
        (i != 0 && r >= 0 && (r as usize) < n).then_some(r as usize)
    };
    for (ln, l) in lines.iter().enumerate() {
        match l {
            Line::V(p) => v.push(Vec3::from(*p)),
            Line::Vn(n) => vn.push(Vec3::from(*n)),
            Line::Vt => vt += 1,
            Line::Mtllib(m) => libs_loaded |= *m == "m.mtl",
            Line::Usemtl(m) => material = (libs_loaded && *m != "nope").then_some(*m),
            Line::F(corners) => {
                let mut resolved = Vec::new();
                for &(vi, ti, ni) in corners {
                    let Some(p) = resolve(vi, v.len()) else {
                        return Expected::ErrorAt(ln + 1);
                    };
                    if ti.is_some_and(|t| resolve(t, vt).is_none()) {
                        return Expected::ErrorAt(ln + 1);
                    }
                    let n = match ni.map(|n| resolve(n, vn.len())) {
                        Some(None) => return Expected::ErrorAt(ln + 1),
                        Some(Some(k)) => Some(vn[k]),
                        None => None,
                    };
                    resolved.push((v[p], n));
                }
                if resolved.len() < 3 {
                    continue;
                }
                for k in 1..resolved.len() - 1 {
                    let c = [resolved[0], resolved[k], resolved[k + 1]];
                    if c.iter().any(|(p, _)| !p.is_finite()) {
                        continue;
                    }
                    let normals = match (c[0].1, c[1].1, c[2].1) {
                        (Some(a), Some(b), Some(d)) => Some([a, b, d]),
                        _ => None,
                    };
                    tris.push(([c[0].0, c[1].0, c[2].0], normals, material));
                }
            }
            _ => {}
        }
    }
    if tris.is_empty() {
        Expected::Nothing
    } else {
        Expected::Triangles(tris)
    }
}

fn same(a: Vec3, b: Vec3) -> bool {
    a.to_array()
        .iter()
        .zip(b.to_array())
        .all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Checks the mesh is well-formed: every index in range, per-triangle arrays aligned, every
/// position used by a triangle finite.
fn well_formed(m: &ObjMesh) -> Result<(), TestCaseError> {
    prop_assert_eq!(m.normal_indices.len(), m.triangles.len());
    prop_assert_eq!(m.triangle_material.len(), m.triangles.len());
    prop_assert!(!m.triangles.is_empty());
    for (t, tri) in m.triangles.iter().enumerate() {
        for &i in tri {
            prop_assert!((i as usize) < m.positions.len());
            prop_assert!(m.positions[i as usize].is_finite());
        }
        if let Some(n) = m.normal_indices[t] {
            prop_assert!(n.iter().all(|&i| (i as usize) < m.normals.len()));
        }
        if let Some(k) = m.triangle_material[t] {
            prop_assert!((k as usize) < m.materials.len());
        }
    }
    Ok(())
}

#[test]
fn generated_obj_files_load_exactly_as_the_obj_rules_say() {
    // Usually a few vertices first, so most faces have something to refer to.
    let leading = proptest::collection::vec([coord(), coord(), coord()].prop_map(Line::V), 0..8);
    let strategy =
        (leading, proptest::collection::vec(line(), 0..40), any::<bool>()).prop_map(|(mut v, rest, crlf)| {
            v.extend(rest);
            (v, crlf)
        });
    fuzz_runner::run(
        "OBJ (structure-aware, with an oracle)",
        strategy,
        4000,
        |(mut lines, crlf)| {
            resolve_codes(&mut lines);
            let text = emit(&lines, crlf);
            let result = load_obj_bytes(text.as_bytes(), &read_mtl);
            let expected = model(&lines);
            let slot = match expected {
                Expected::ErrorAt(_) => 0,
                Expected::Nothing => 1,
                Expected::Triangles(_) => 2,
            };
            COUNTS[slot].fetch_add(1, Relaxed);
            match (expected, result) {
                (Expected::ErrorAt(line), Err(e)) => prop_assert_eq!(e.line, Some(line), "{}\n{}", e, text),
                (Expected::Nothing, Err(e)) => {
                    prop_assert!(e.message.contains("nothing to render"), "{}", e)
                }
                (Expected::Triangles(tris), Ok(m)) => {
                    well_formed(&m)?;
                    prop_assert_eq!(m.triangles.len(), tris.len(), "{}", text);
                    for (t, (p, n, mat)) in tris.iter().enumerate() {
                        // In the file's coordinates: a mesh far from the origin for its size is
                        // stored relative to `origin`, which loses nothing.
                        let got = m.triangles[t].map(|i| (m.origin + m.positions[i as usize].as_dvec3()).as_vec3());
                        prop_assert!(
                            (0..3).all(|k| same(got[k], p[k])),
                            "triangle {} positions {:?} vs {:?}",
                            t,
                            got,
                            p
                        );
                        let got_n = m.normal_indices[t].map(|ni| ni.map(|i| m.normals[i as usize]));
                        match (got_n, n) {
                            (None, None) => {}
                            (Some(g), Some(e)) => prop_assert!((0..3).all(|k| same(g[k], e[k]))),
                            (g, e) => prop_assert!(false, "triangle {} normals {:?} vs {:?}", t, g, e),
                        }
                        let got_mat = m.triangle_material[t].map(|k| m.materials[k as usize].name.as_str());
                        prop_assert_eq!(got_mat, *mat, "triangle {} material", t);
                    }
                }
                (expected, got) => prop_assert!(
                    false,
                    "expected {:?}, got {:?}\n{}",
                    expected,
                    got.map(|m| m.triangles.len()),
                    text
                ),
            }
            Ok(())
        },
    );
    let [e, n, t] = take_counts();
    println!(
        "  {e} with a bad index (line checked), {n} with nothing to render, {t} meshes checked triangle by triangle"
    );
}

const BASE: &str = "mtllib m.mtl\no cube\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
vt 0 0\nvt 1 0\nvn 0 0 -1\nvn 0 0 1\nusemtl red\nf 1/1/1 4/2/1 3/1/1 2/2/1\nf 5//2 6//2 7//2 8//2\n\
g side\nusemtl blue\nf 1 2 6 5\nf -7 -3 -2 -6\nf 4 8 7\nf 4 7 3\nf 1 5 8 4\n";

fn mutated() -> impl Strategy<Value = Vec<u8>> {
    let byte = prop_oneof![4 => proptest::sample::select(&b"0123456789-/ \nfvn.#"[..]), 1 => any::<u8>()];
    mutate::mutations(BASE, byte.boxed(), 8)
}

#[test]
fn mutated_obj_files_never_panic_and_loaded_ones_render() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz_obj");
    std::fs::create_dir_all(&dir).expect("folder");
    std::fs::write(dir.join("m.mtl"), MTL).expect("mtl");
    let obj = dir.join("mesh.obj");
    let scene_path = dir.join("scene.toml");
    let scene_text = String::from(
        "[camera]\nposition = [0.5, 0.5, 3.0]\nlook_at = [0.5, 0.5, 0.0]\n[render]\nwidth = 6\nheight = 4\nspp = 1\n\
         [[lights]]\nkind = \"point\"\nposition = [1.0, 2.0, 3.0]\nintensity = 10.0\n\
         [[objects]]\nkind = \"mesh\"\npath = \"mesh.obj\"\nshading = \"smooth\"\n",
    );
    let desc = parse_scene_str(&scene_text, &scene_path).expect("wrapper scene");
    let src = SceneSource::for_file(&scene_path, Some(scene_text.clone()));
    fuzz_runner::run("OBJ (raw byte mutations, rendered)", mutated(), 1500, |bytes| {
        let Ok(m) = load_obj_bytes(&bytes, &read_mtl) else {
            COUNTS[0].fetch_add(1, Relaxed);
            return Ok(());
        };
        COUNTS[2].fetch_add(1, Relaxed);
        well_formed(&m)?;
        // The whole path: file, builder (normals, transform, BVH), a tiny render.
        std::fs::write(&obj, &bytes).expect("write");
        let scene = SceneBuilder::default()
            .build(&desc, &src)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        let out = render_image(
            &scene,
            &RenderOptions {
                threads: 1,
                ..Default::default()
            },
            &|_| {},
        );
        let bad = out.film.linear_image().iter().filter(|p| !p.is_finite()).count();
        prop_assert_eq!(bad, 0);
        Ok(())
    });
    let [e, _, r] = take_counts();
    println!("  {e} refused with an error, {r} loaded and rendered");
}
