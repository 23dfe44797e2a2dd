//! `glint render` on bad command lines and unwritable outputs (exit status 2 for usage, 1
//! for everything else, a message naming the flag or file, nothing half-written), and on
//! weird-but-valid scenes (no objects, no lights, the camera inside a sphere or a glass
//! ball): an image with no NaN or infinite pixel.

use glint::image_io::load_linear_image;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn glint(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glint"))
        .args(args)
        .output()
        .expect("run glint")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn folder(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("folder");
    d
}

const SCENE: &str = "[camera]\nposition = [0.0, 1.0, 5.0]\nlook_at = [0.0, 1.0, 0.0]\n[render]\nwidth = 16\nheight = 12\nspp = 2\n\
[[materials]]\nname = \"grey\"\n[[lights]]\nkind = \"point\"\nposition = [2.0, 4.0, 3.0]\nintensity = 50.0\n\
[[objects]]\nkind = \"sphere\"\nmaterial = \"grey\"\ncenter = [0.0, 1.0, 0.0]\nradius = 1.0\n";

fn scene_file(dir: &Path, text: &str) -> String {
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).expect("scene");
    p.display().to_string()
}

/// Asserts a usage error: status 2, the message mentions every `needle`, and where to read
/// the usage.
fn assert_usage(args: &[&str], needles: &[&str]) {
    let o = glint(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    for n in needles {
        assert!(e.contains(n), "{args:?}: '{n}' missing from: {e}");
    }
    assert!(e.starts_with("error: ") && e.contains("try '--help'"), "{args:?}: {e}");
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn bad_flags_and_values_are_usage_errors_naming_them() {
    let dir = folder("flags");
    let s = scene_file(&dir, SCENE);
    let out = dir.join("o.png").display().to_string();
    assert_usage(&["--bogus"], &["'--bogus'"]);
    assert_usage(&["render"], &["required", "<SCENE>"]);
    assert_usage(&["render", &s], &["required", "--output <FILE>"]);
    assert_usage(&["render", &s, "-o"], &["a value is required for '--output <FILE>'"]);
    assert_usage(&["render", &s, "-o", &out, "--frobnicate"], &["'--frobnicate'"]);
    assert_usage(&["render", &s, "-o", &out, "extra.toml"], &["'extra.toml'"]);
    assert_usage(
        &["render", &s, "-o", &out, "--spp"],
        &["a value is required for '--spp <N>'"],
    );
    assert_usage(&["render", &s, "-o", &out, "--spp", "zero"], &["--spp", "'zero'"]);
    assert_usage(&["render", &s, "-o", &out, "--spp", "0"], &["--spp", "'0'"]);
    assert_usage(&["render", &s, "-o", &out, "--spp", "-3"], &["--spp", "'-3'"]);
    assert_usage(&["render", &s, "-o", &out, "--width", "0"], &["--width", "'0'"]);
    assert_usage(&["render", &s, "-o", &out, "--height", "1.5"], &["--height", "'1.5'"]);
    assert_usage(&["render", &s, "-o", &out, "--threads", "0"], &["--threads", "'0'"]);
    assert_usage(&["render", &s, "-o", &out, "--threads", "99999"], &["--threads"]);
    assert_usage(&["render", &s, "-o", &out, "--seed", "-1"], &["--seed", "'-1'"]);
    assert_usage(
        &["render", &s, "-o", &out, "--exposure", "nan"],
        &["--exposure", "'nan'"],
    );
    assert_usage(&["render", &s, "-o", &out, "--exposure", "1e9"], &["--exposure"]);
    assert_usage(&["render", &s, "-o", &out, "--adaptive", "-1"], &["--adaptive", "'-1'"]);
    assert_usage(
        &["render", &s, "-o", &out, "--adaptive", "inf"],
        &["--adaptive", "'inf'"],
    );
    assert_usage(
        &["render", &s, "-o", &out, "--adaptive-min-spp", "0"],
        &["--adaptive-min-spp", "'0'"],
    );
    assert_usage(
        &["render", &s, "-o", &out, "--adaptive-radius", "9"],
        &["--adaptive-radius", "'9'"],
    );
    assert_usage(
        &["render", &s, "-o", &out, "--stats"],
        &["a value is required for '--stats <FILE.json>'"],
    );
    // A misspelt flag gets a suggestion.
    assert_usage(
        &["render", &s, "-o", &out, "--sp", "3"],
        &["'--sp'", "similar argument exists: '--spp'"],
    );
    assert_usage(&["a.toml", "b.toml"], &["'b.toml'"]);
    // A resolution set by flags is refused by the flags' names, with the memory it needs.
    assert_usage(
        &["render", &s, "-o", &out, "--width", "100000", "--height", "100000"],
        &["--width/--height", "100000x100000", "GiB"],
    );
    assert!(!Path::new(&out).exists(), "nothing written after a usage error");
}

#[test]
fn help_prints_usage_and_succeeds() {
    let o = glint(&["--help"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&o.stdout).contains("glint render SCENE.toml"));
    for sub in ["render", "compare", "inspect"] {
        let o = glint(&[sub, "--help"]);
        assert_eq!(o.status.code(), Some(0), "{sub} --help");
        assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("Usage: glint {sub}")));
    }
    let o = glint(&["completions", "bash"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&o.stdout).contains("--adaptive-radius"));
}

#[test]
fn unknown_or_missing_extensions_are_refused() {
    let dir = folder("ext");
    let s = scene_file(&dir, SCENE);
    for name in ["out.jpg", "out", "out.png.bak", "out."] {
        let out = dir.join(name).display().to_string();
        assert_usage(&["render", &s, "-o", &out], &["unknown extension", ".png or .exr"]);
        assert!(!Path::new(&out).exists());
    }
    // Upper-case extensions are the same formats.
    let out = dir.join("OUT.PNG").display().to_string();
    let o = glint(&["render", &s, "-o", &out, "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// Asserts a failed render (status 1) whose message names `name`, leaving `dir` as it was.
fn assert_cannot_write(args: &[&str], name: &str, dir: &Path) {
    let before = list(dir);
    let o = glint(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
    assert!(e.contains(name) && e.contains("cannot write"), "{args:?}: {e}");
    assert_eq!(list(dir), before, "{args:?} left files behind");
}

fn list(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("list")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn unwritable_outputs_fail_before_rendering() {
    let dir = folder("unwritable");
    let s = scene_file(&dir, SCENE);
    let missing = dir.join("no_such_folder/out.png").display().to_string();
    assert_cannot_write(&["render", &s, "-o", &missing], "no_such_folder", &dir);
    let is_dir = dir.join("a_folder.png");
    std::fs::create_dir(&is_dir).expect("mkdir");
    assert_cannot_write(
        &["render", &s, "-o", &is_dir.display().to_string()],
        "a_folder.png",
        &dir,
    );
    let file = dir.join("plain_file");
    std::fs::write(&file, b"x").expect("file");
    let under_file = file.join("out.png").display().to_string();
    assert_cannot_write(&["render", &s, "-o", &under_file], "plain_file", &dir);
    // The statistics file is checked before anything is rendered or written, too.
    let out = dir.join("image.png").display().to_string();
    assert_cannot_write(&["render", &s, "-o", &out, "--stats", &missing], "no_such_folder", &dir);
    // A folder no one can create files in, even root: /proc.
    if Path::new("/proc/self").exists() {
        let o = glint(&["render", &s, "-o", "/proc/glint-test.png"]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{e}");
        assert!(e.contains("/proc/glint-test.png") && e.contains("cannot"), "{e}");
    }
}

#[test]
fn a_broken_scene_is_an_error_naming_file_line_and_field() {
    let dir = folder("broken");
    let s = scene_file(&dir, &SCENE.replace("radius = 1.0", "radius = -2.0"));
    let out = dir.join("o.png").display().to_string();
    let o = glint(&["render", &s, "-o", &out]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1));
    assert!(e.contains("scene.toml:18:") && e.contains("objects[0].radius"), "{e}");
    assert!(!Path::new(&out).exists());
    let o = glint(&["render", &dir.join("nope.toml").display().to_string(), "-o", &out]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("nope.toml: cannot open"), "{}", stderr(&o));
}

/// Renders `text` to EXR through the binary and returns the linear pixels.
fn render_exr(dir: &Path, text: &str) -> Vec<glam::Vec3> {
    let s = scene_file(dir, text);
    let out = dir.join("o.exr");
    let stats = dir.join("stats.json");
    let o = glint(&[
        "render",
        &s,
        "-o",
        &out.display().to_string(),
        "--stats",
        &stats.display().to_string(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).expect("stats")).expect("stats JSON");
    assert!(json["samples"].as_u64().is_some_and(|n| n > 0), "{json}");
    let (w, h, px) = load_linear_image(&out).expect("read EXR");
    assert_eq!((w, h), (16, 12));
    px
}

fn assert_finite(name: &str, px: &[glam::Vec3]) {
    let bad = px.iter().filter(|p| !p.is_finite()).count();
    assert_eq!(bad, 0, "{name}: {bad} non-finite pixels");
}

#[test]
fn weird_but_valid_scenes_render_finite_images() {
    let dir = folder("weird");
    let objects_start = SCENE.find("[[objects]]").expect("objects");
    let lights_start = SCENE.find("[[lights]]").expect("lights");
    let no_objects = &SCENE[..objects_start];
    let px = render_exr(&dir, no_objects);
    assert_finite("no objects", &px);
    assert!(
        px.iter().all(|p| *p == glam::Vec3::ZERO),
        "an empty scene is its (black) background"
    );

    let no_lights = format!("{}{}", &SCENE[..lights_start], &SCENE[objects_start..]);
    let px = render_exr(&dir, &no_lights);
    assert_finite("no lights", &px);
    assert!(
        px.iter().all(|p| *p == glam::Vec3::ZERO),
        "nothing is lit without lights"
    );

    let background = no_objects.replace("spp = 2\n", "spp = 2\nbackground = [0.25, 0.5, 1.0]\n");
    let px = render_exr(&dir, &background);
    assert!(
        px.iter().all(|p| *p == glam::Vec3::new(0.25, 0.5, 1.0)),
        "background seen by every ray"
    );

    let inside = SCENE.replace("radius = 1.0", "radius = 20.0");
    assert_finite("camera inside a sphere", &render_exr(&dir, &inside));

    let glass = inside
        .replace("name = \"grey\"\n", "name = \"grey\"\ntransparency = 1.0\nior = 1.5\n")
        .replace("spp = 2\n", "spp = 2\nmax_depth = 64\nmin_contribution = 0.0\n");
    assert_finite("camera inside glass", &render_exr(&dir, &glass));

    let mirror = inside
        .replace("name = \"grey\"\n", "name = \"grey\"\nreflectivity = 1.0\n")
        .replace("spp = 2\n", "spp = 2\nmax_depth = 64\nmin_contribution = 0.0\n");
    assert_finite("inside a mirror ball", &render_exr(&dir, &mirror));

    let light_inside = SCENE.replace("position = [2.0, 4.0, 3.0]", "position = [0.0, 1.0, 0.0]");
    assert_finite("light inside the sphere", &render_exr(&dir, &light_inside));
    let light_on_surface = SCENE.replace("position = [2.0, 4.0, 3.0]", "position = [0.0, 2.0, 0.0]");
    assert_finite("light on the surface", &render_exr(&dir, &light_on_surface));
    let huge = SCENE
        .replace("radius = 1.0", "radius = 1e30")
        .replace("center = [0.0, 1.0, 0.0]", "center = [0.0, 1.0, -2e30]");
    assert_finite("a sphere of radius 1e30", &render_exr(&dir, &huge));
    let tiny = SCENE.replace("radius = 1.0", "radius = 1e-30");
    assert_finite("a sphere of radius 1e-30", &render_exr(&dir, &tiny));
}

#[test]
fn an_unpruned_ray_tree_is_warned_about() {
    let dir = folder("unpruned");
    let glass = SCENE
        .replace("name = \"grey\"\n", "name = \"grey\"\ntransparency = 1.0\n")
        .replace("radius = 1.0", "radius = 20.0");
    let out = dir.join("o.png").display().to_string();
    let warned = |text: &str| {
        let s = scene_file(&dir, text);
        let o = glint(&["render", &s, "-o", &out, "--quiet"]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        stderr(&o).contains("warning: render.min_contribution = 0 with max_depth = 40")
    };
    let unpruned = glass.replace("spp = 2\n", "spp = 2\nmax_depth = 40\nmin_contribution = 0.0\n");
    assert!(warned(&unpruned));
    assert!(!warned(
        &unpruned.replace("min_contribution = 0.0", "min_contribution = 0.001")
    ));
    assert!(!warned(&unpruned.replace("transparency = 1.0\n", "")));
}

/// `--adaptive`, `--adaptive-min-spp` and `--adaptive-radius` reach the render: the sample
/// count in `--stats` falls with adaptive sampling and a wider neighbourhood takes more.
#[test]
fn adaptive_flags_reach_the_render() {
    let dir = folder("adaptive");
    let s = scene_file(
        &dir,
        &SCENE.replace("width = 16\nheight = 12\nspp = 2", "width = 48\nheight = 36\nspp = 16"),
    );
    let samples = |extra: &[&str]| {
        let (out, stats) = (dir.join("a.png"), dir.join("a.json"));
        let mut args = vec!["render", &s, "-o", out.to_str().expect("utf8"), "--quiet"];
        args.extend(["--stats", stats.to_str().expect("utf8")]);
        args.extend(extra);
        let o = glint(&args);
        assert!(o.status.success(), "{extra:?}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).expect("stats")).expect("json");
        v["samples"].as_u64().expect("samples")
    };
    let uniform = samples(&[]);
    assert_eq!(uniform, 48 * 36 * 16);
    let pixel = samples(&[
        "--adaptive",
        "0.01",
        "--adaptive-min-spp",
        "2",
        "--adaptive-radius",
        "0",
    ]);
    let wide = samples(&[
        "--adaptive",
        "0.01",
        "--adaptive-min-spp",
        "2",
        "--adaptive-radius",
        "3",
    ]);
    assert!(pixel < wide && wide < uniform, "{pixel} / {wide} / {uniform}");
}
