//! Property-based fuzzing of the scene parser and builder (proptest):
//! - structure-aware: generated TOML scenes whose tables hold valid and invalid keys with
//!   random values (NaN, infinities, negatives, huge numbers, wrong types, unknown kinds and
//!   names), biased toward almost-valid scenes so validation and rendering are reached;
//! - raw: random byte edits of a valid scene file, read from disk like a user's file.
//!
//! Properties: no panic; an error names the file and, when it has a line, one inside the
//! text; a scene that builds renders a tiny image with every pixel finite and saves back to
//! TOML that parses to the same description.
//!
//! Default run: a few thousand inputs. Long run:
//! `GLINT_FUZZ_CASES=200000 cargo test --release --test robustness fuzz_scene:: -- --nocapture`.

use crate::support::{fuzz_runner, mutate};

use glint::scene::{SceneBuilder, SceneSource};
use glint::scene_desc::{SceneDesc, SceneError, parse_scene_str, scene_to_toml};
use glint::tracer::render::{RenderOptions, render_image};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

/// How far inputs got: parse errors, build errors, rendered (shows the generator reaches
/// every stage).
static STAGES: [AtomicUsize; 3] = [AtomicUsize::new(0), AtomicUsize::new(0), AtomicUsize::new(0)];

fn print_stages(name: &str) {
    let [p, b, r] = &STAGES;
    println!(
        "  {name}: {} parse errors, {} validation errors, {} rendered",
        p.swap(0, Relaxed),
        b.swap(0, Relaxed),
        r.swap(0, Relaxed)
    );
}

/// A TOML value as the generator emits it.
#[derive(Clone, Debug)]
enum Val {
    Float(f32),
    Int(i64),
    Str(String),
    Bool(bool),
    Array(Vec<Val>),
}

impl Val {
    fn emit(&self, out: &mut String) {
        match self {
            Val::Float(f) if f.is_nan() => out.push_str("nan"),
            Val::Float(f) if f.is_infinite() => out.push_str(if *f > 0.0 { "inf" } else { "-inf" }),
            Val::Float(f) => out.push_str(&format!("{f:?}")),
            Val::Int(i) => out.push_str(&i.to_string()),
            Val::Str(s) => out.push_str(&toml::Value::String(s.clone()).to_string()),
            Val::Bool(b) => out.push_str(&b.to_string()),
            Val::Array(v) => {
                out.push('[');
                for (i, x) in v.iter().enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    x.emit(out);
                }
                out.push(']');
            }
        }
    }
}

fn float() -> impl Strategy<Value = f32> {
    prop_oneof![
        6 => -10.0f32..10.0,
        1 => Just(0.0f32),
        1 => Just(-0.0f32),
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => prop_oneof![Just(1e30f32), Just(-1e30), Just(1e-30), Just(f32::MAX), Just(f32::MIN_POSITIVE)],
        1 => any::<f32>(),
    ]
}

const WORDS: &[&str] = &[
    "grey",
    "glass",
    "a",
    "b",
    "sphere",
    "mesh",
    "point",
    "directional",
    "spot",
    "lambert",
    "blinn_phong",
    "metal",
    "flat",
    "smooth",
    "auto",
    "angle",
    "area",
    "",
    " ",
    "../meshes/tetra.obj",
    "missing.obj",
    "💥",
    "x\"y",
];

fn word() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => proptest::sample::select(WORDS).prop_map(str::to_string),
        1 => "\\PC{0,12}",
    ]
}

fn vec3() -> impl Strategy<Value = Val> {
    prop_oneof![
        40 => [float(), float(), float()].prop_map(|v| Val::Array(v.iter().map(|&f| Val::Float(f)).collect())),
        1 => proptest::collection::vec(float().prop_map(Val::Float), 0..5).prop_map(Val::Array),
        1 => prop_oneof![Just(Val::Int(3)), Just(Val::Str("up".into())), Just(Val::Bool(true))],
    ]
}

fn value() -> BoxedStrategy<Val> {
    prop_oneof![
        3 => float().prop_map(Val::Float),
        2 => prop_oneof![0i64..20, any::<i64>(), Just(-1i64), Just(1i64 << 40)].prop_map(Val::Int),
        2 => word().prop_map(Val::Str),
        1 => any::<bool>().prop_map(Val::Bool),
        2 => vec3(),
    ]
    .boxed()
}

/// The keys each table knows, with how often each is present (required keys usually are).
fn keys_of(table: &str) -> &'static [(&'static str, f64)] {
    match table {
        "camera" => &[
            ("up", 0.2),
            ("vfov_deg", 0.3),
            ("aperture_radius", 0.1),
            ("focus_distance", 0.1),
        ],
        "render" => &[
            ("max_depth", 0.4),
            ("background", 0.3),
            ("shading", 0.3),
            ("seed", 0.2),
            ("min_contribution", 0.2),
            ("adaptive_threshold", 0.2),
            ("adaptive_min_spp", 0.2),
            ("adaptive_radius", 0.2),
            ("exposure_ev", 0.2),
        ],
        "materials" => &[
            ("name", 0.98),
            ("kind", 0.5),
            ("albedo", 0.5),
            ("specular", 0.3),
            ("shininess", 0.3),
            ("reflectivity", 0.3),
            ("transparency", 0.3),
            ("ior", 0.3),
            ("fresnel", 0.2),
        ],
        "lights" => &[
            ("kind", 0.98),
            ("name", 0.2),
            ("position", 0.6),
            ("direction", 0.4),
            ("color", 0.3),
            ("intensity", 0.98),
        ],
        _ => &[
            ("kind", 0.98),
            ("name", 0.2),
            ("material", 0.8),
            ("center", 0.6),
            ("radius", 0.6),
            ("path", 0.3),
            ("shading", 0.2),
            ("normal_weighting", 0.1),
            ("translate", 0.3),
            ("rotate_deg", 0.3),
            ("scale", 0.3),
        ],
    }
}

/// A value that is usually right for `key` in `table`, sometimes anything.
fn value_for(table: &'static str, key: &'static str) -> BoxedStrategy<Val> {
    let pick = |words: &'static [&'static str]| {
        proptest::sample::select(words)
            .prop_map(|w| Val::Str(w.to_string()))
            .boxed()
    };
    let typical: BoxedStrategy<Val> = match (table, key) {
        ("materials", "kind") => pick(&["lambert", "blinn_phong"]),
        ("lights", "kind") => pick(&["point", "directional"]),
        (_, "kind") => pick(&["sphere", "mesh"]),
        (_, "name" | "material") => pick(&["a", "b", "grey"]),
        (_, "path") => pick(&["../meshes/tetra.obj", "../meshes/mixed_quads_ngons.obj", "missing.obj"]),
        ("render", "shading") => pick(&["flat", "smooth", "auto"]),
        (_, "shading") => pick(&["flat", "smooth"]),
        (_, "normal_weighting") => pick(&["angle", "area"]),
        (_, "fresnel") => any::<bool>().prop_map(Val::Bool).boxed(),
        (_, "position" | "look_at" | "center" | "translate" | "rotate_deg" | "direction" | "up") => vec3().boxed(),
        (_, "albedo" | "specular" | "color" | "background") => [0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0]
            .prop_map(|v| Val::Array(v.iter().map(|&f| Val::Float(f)).collect()))
            .boxed(),
        (_, "spp" | "adaptive_min_spp") => (1i64..3).prop_map(Val::Int).boxed(),
        (_, "max_depth") => (0i64..8).prop_map(Val::Int).boxed(),
        (_, "adaptive_radius") => (0i64..10).prop_map(Val::Int).boxed(),
        (_, "seed") => (0i64..1000).prop_map(Val::Int).boxed(),
        (_, "reflectivity" | "transparency" | "min_contribution" | "adaptive_threshold" | "aperture_radius") => {
            (0.0f32..0.5).prop_map(Val::Float).boxed()
        }
        (_, "exposure_ev") => (-3.0f32..3.0).prop_map(Val::Float).boxed(),
        _ => prop_oneof![0.01f32..50.0, float()].prop_map(Val::Float).boxed(),
    };
    prop_oneof![30 => typical, 1 => value()].boxed()
}

/// One table: its header and entries, each key at most once, now and then an unknown key.
fn table(name: &'static str) -> impl Strategy<Value = (String, Vec<(String, Val)>)> {
    let entries: Vec<BoxedStrategy<Option<(String, Val)>>> = keys_of(name)
        .iter()
        .map(|&(k, p)| proptest::option::weighted(p, value_for(name, k).prop_map(move |v| (k.to_string(), v))).boxed())
        .collect();
    let unknown = proptest::option::weighted(
        0.015,
        (
            proptest::sample::select(&["radiuss", "fov", "threads", "color_rgb", "size"][..]),
            value(),
        )
            .prop_map(|(k, v)| (k.to_string(), v)),
    );
    let header = if matches!(name, "camera" | "render") {
        format!("[{name}]")
    } else {
        format!("[[{name}]]")
    };
    (entries, unknown).prop_map(move |(e, u)| {
        (
            header.clone(),
            e.into_iter().chain(std::iter::once(u)).flatten().collect(),
        )
    })
}

/// A whole scene: a nearly valid camera and render table, then random tables.
fn scene_text() -> impl Strategy<Value = String> {
    let point = || {
        prop_oneof![
            9 => [-5.0f32..5.0, -5.0f32..5.0, -5.0f32..5.0].prop_map(|v| Val::Array(v.iter().map(|&f| Val::Float(f)).collect())),
            1 => vec3(),
        ]
    };
    let camera = (point(), point(), table("camera"), proptest::bool::weighted(0.97));
    let render = (1i64..6, 1i64..6, table("render"));
    let rest = proptest::collection::vec(
        prop_oneof![
            10 => table("materials"),
            10 => table("lights"),
            12 => table("objects"),
            1 => table("extra")
        ],
        0..7,
    );
    (camera, render, rest).prop_map(|((pos, look, cam, keep_camera), (w, h, render), rest)| {
        let mut s = String::new();
        if keep_camera {
            s.push_str("[camera]\nposition = ");
            pos.emit(&mut s);
            s.push_str("\nlook_at = ");
            look.emit(&mut s);
            s.push('\n');
        } else {
            emit_table(&mut s, &cam.0, &cam.1);
        }
        for (k, v) in &cam.1 {
            if keep_camera && k != "position" && k != "look_at" {
                emit_entry(&mut s, k, v);
            }
        }
        s.push_str(&format!("[render]\nwidth = {w}\nheight = {h}\nspp = 1\n"));
        for (k, v) in &render.1 {
            if !matches!(k.as_str(), "width" | "height" | "spp") {
                emit_entry(&mut s, k, v);
            }
        }
        for (header, entries) in &rest {
            emit_table(&mut s, header, entries);
        }
        s
    })
}

fn emit_entry(s: &mut String, k: &str, v: &Val) {
    s.push_str(k);
    s.push_str(" = ");
    v.emit(s);
    s.push('\n');
}

fn emit_table(s: &mut String, header: &str, entries: &[(String, Val)]) {
    s.push_str(header);
    s.push('\n');
    for (k, v) in entries {
        emit_entry(s, k, v);
    }
}

fn scene_path() -> PathBuf {
    // Inside the corpus folder, so `../meshes/tetra.obj` resolves to a real mesh.
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/hostile/scenes/fuzz.toml")
}

/// The error properties: it names the file, and its line lies inside the text.
fn check_error(e: &SceneError, path: &Path, text: &str) -> Result<(), TestCaseError> {
    let msg = e.to_string();
    prop_assert!(
        msg.starts_with(&path.display().to_string()),
        "error does not name the file: {msg}"
    );
    let lines = text.lines().count().max(1) as u32;
    if let SceneError::Syntax { at: Some(at), .. } | SceneError::Field { at: Some(at), .. } = e {
        prop_assert!(
            at.line >= 1 && at.line <= lines + 1,
            "line {} of {lines}: {msg}",
            at.line
        );
    }
    Ok(())
}

/// Builds and, when that succeeds, renders a tiny image and round-trips the description.
fn check_scene(text: &str, path: &Path) -> Result<(), TestCaseError> {
    let mut desc: SceneDesc = match parse_scene_str(text, path) {
        Ok(d) => d,
        Err(e) => {
            if std::env::var_os("GLINT_FUZZ_DEBUG").is_some() {
                eprintln!("{e}");
            }
            STAGES[0].fetch_add(1, Relaxed);
            return check_error(&e, path, text);
        }
    };
    // Bound the work per input; the sizes themselves are covered by the corpus.
    desc.render.width = desc.render.width.min(6);
    desc.render.height = desc.render.height.min(4);
    desc.render.spp = desc.render.spp.min(2);
    desc.render.adaptive_min_spp = desc.render.adaptive_min_spp.min(2);
    let src = SceneSource::for_file(path, Some(text.to_string()));
    let scene = match SceneBuilder::default().build(&desc, &src) {
        Ok(s) => s,
        Err(e) => {
            STAGES[1].fetch_add(1, Relaxed);
            return check_error(&e, path, text);
        }
    };
    STAGES[2].fetch_add(1, Relaxed);
    let out = render_image(
        &scene,
        &RenderOptions {
            threads: 1,
            ..Default::default()
        },
        &|_| {},
    );
    let bad = out.film.linear_image().iter().filter(|p| !p.is_finite()).count();
    prop_assert_eq!(bad, 0, "non-finite pixels in\n{}", text);
    let back = parse_scene_str(&scene_to_toml(&desc), path);
    prop_assert_eq!(
        back.as_ref().ok(),
        Some(&desc),
        "save/load round trip changed the scene:\n{}",
        text
    );
    Ok(())
}

#[test]
fn generated_scenes_never_panic_and_valid_ones_render() {
    let path = scene_path();
    fuzz_runner::run("scene (structure-aware TOML)", scene_text(), 3000, |text| {
        check_scene(&text, &path)
    });
    print_stages("structure-aware");
}

const BASE: &str = "[camera]\nposition = [0.0, 1.0, 4.0]\nlook_at = [0.0, 0.5, 0.0]\nvfov_deg = 50.0\n\
[render]\nwidth = 6\nheight = 4\nspp = 1\nmax_depth = 6\n\
[[materials]]\nname = \"a\"\nkind = \"blinn_phong\"\nreflectivity = 0.3\n\
[[materials]]\nname = \"b\"\ntransparency = 0.9\nior = 1.3\n\
[[lights]]\nkind = \"point\"\nposition = [1.0, 3.0, 2.0]\nintensity = 20.0\n\
[[lights]]\nkind = \"directional\"\ndirection = [0.0, -1.0, -1.0]\nintensity = 1.0\n\
[[objects]]\nkind = \"sphere\"\nmaterial = \"a\"\ncenter = [0.0, 0.5, 0.0]\nradius = 0.5\n\
[[objects]]\nkind = \"mesh\"\npath = \"../meshes/tetra.obj\"\nmaterial = \"b\"\nscale = [1.0, 2.0, 1.0]\nrotate_deg = [0.0, 45.0, 0.0]\n";

/// 1-8 edits: overwrite a byte, insert bytes, delete a range.
fn mutated_bytes() -> impl Strategy<Value = Vec<u8>> {
    // Mostly printable ASCII (digits, brackets, quotes: the bytes that keep a file TOML-ish),
    // sometimes any byte.
    let byte = prop_oneof![3 => b' '..=b'~', 1 => any::<u8>()];
    mutate::mutations(BASE, byte.boxed(), 12)
}

#[test]
fn mutated_scene_files_never_panic() {
    let path = scene_path().with_file_name("fuzz_raw.toml");
    let file = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz_scene_raw.toml");
    fuzz_runner::run("scene (raw byte mutations)", mutated_bytes(), 2000, |bytes| {
        // Through the file reader (UTF-8 and size checks), as a user's file would go.
        std::fs::write(&file, &bytes).expect("write");
        match SceneSource::read(&file) {
            Ok(_) => {}
            Err(e) => check_error(&e, &file, &String::from_utf8_lossy(&bytes))?,
        }
        match String::from_utf8(bytes) {
            Ok(text) => check_scene(&text, &path),
            Err(_) => Ok(()),
        }
    });
    print_stages("raw");
}
