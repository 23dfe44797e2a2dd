//! The same scene, settings and seed give the same bytes whatever the thread count, through
//! the real `glint render` binary.

use super::support::{root, scratch};
use std::process::Command;

fn render_bytes(scene: &str, threads: u32, out: &str, extra: &[&str]) -> Vec<u8> {
    let dir = scratch("determinism");
    let path = dir.join(out);
    let status = Command::new(env!("CARGO_BIN_EXE_glint"))
        .args(["render", scene, "-o"])
        .arg(&path)
        .args(["--width", "96", "--height", "72", "--spp", "3", "--quiet", "--threads"])
        .arg(threads.to_string())
        .args(extra)
        .current_dir(root())
        .status()
        .expect("run glint");
    assert!(status.success());
    std::fs::read(&path).expect("output written")
}

#[test]
fn png_bytes_identical_for_1_2_and_3_threads() {
    for scene in ["scenes/default.toml", "scenes/spheres.toml"] {
        let one = render_bytes(scene, 1, "t1.png", &[]);
        assert_eq!(one, render_bytes(scene, 2, "t2.png", &[]), "{scene}: 1 vs 2 threads");
        assert_eq!(one, render_bytes(scene, 3, "t3.png", &[]), "{scene}: 1 vs 3 threads");
    }
}

#[test]
fn exr_bytes_identical_across_threads_and_seed_changes_the_image() {
    let a = render_bytes("scenes/default.toml", 1, "a.exr", &[]);
    assert_eq!(a, render_bytes("scenes/default.toml", 2, "b.exr", &[]));
    let c = render_bytes("scenes/default.toml", 2, "c.exr", &["--seed", "7"]);
    assert_ne!(a, c, "a different seed must move the samples");
}

#[test]
fn stats_json_has_the_documented_fields() {
    let dir = scratch("determinism");
    let stats = dir.join("stats.json");
    let status = Command::new(env!("CARGO_BIN_EXE_glint"))
        .args(["render", "scenes/spheres.toml", "-o"])
        .arg(dir.join("s.png"))
        .args([
            "--width",
            "64",
            "--height",
            "48",
            "--spp",
            "2",
            "--threads",
            "2",
            "--quiet",
            "--stats",
        ])
        .arg(&stats)
        .current_dir(root())
        .status()
        .expect("run glint");
    assert!(status.success());
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).expect("stats")).expect("json");
    for key in [
        "width",
        "height",
        "spp",
        "threads",
        "render_seconds",
        "load_seconds",
        "accel_build_seconds",
        "triangles",
        "rays",
        "nonfinite_samples",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["width"], 64);
    assert_eq!(v["spp"], 2);
    assert_eq!(v["threads"], 2);
    assert_eq!(v["rays"]["primary"], 64 * 48 * 2);
    for kind in ["shadow", "reflection", "refraction"] {
        assert!(v["rays"][kind].as_u64().expect("count") > 0, "{kind}");
    }
    assert_eq!(v["nonfinite_samples"], 0);
}
