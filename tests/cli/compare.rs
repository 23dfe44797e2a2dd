//! Image comparison against truth: metrics of images written to and read back from PNG and
//! EXR, the sRGB round trip within the stated 8-bit tolerance, and the `glint compare` and
//! `glint render --reference` commands (output, JSON, exit codes, errors naming the file).

use glam::Vec3;
use glint::compare::{EIGHT_BIT_TOLERANCE, Image, compare_to_reference, metrics};
use glint::image_io::save_image;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn folder(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("compare").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("folder");
    d
}

fn glint(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glint"))
        .args(args)
        .output()
        .expect("run glint")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A smooth gradient with every 8-bit level's neighbourhood covered.
fn gradient(w: u32, h: u32) -> Vec<Vec3> {
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32 / (w - 1) as f32, (i / w) as f32 / (h - 1) as f32);
            Vec3::new(x, y, 0.5 * (x + y))
        })
        .collect()
}

#[test]
fn srgb_round_trip_is_within_the_eight_bit_tolerance() {
    let d = folder("roundtrip");
    let (w, h) = (64, 32);
    let px = gradient(w, h);
    let png = d.join("g.png");
    save_image(&png, &px, w, h, 0.0).expect("write");
    let back = Image::load(&png).expect("read");
    assert!(back.eight_bit);
    let m = metrics(w, h, &back.pixels, &px).expect("same size");
    assert!(m.max_abs_diff <= EIGHT_BIT_TOLERANCE, "{m:?} vs {EIGHT_BIT_TOLERANCE}");
    assert!(m.rmse > 0.0 && m.rmse < EIGHT_BIT_TOLERANCE);
    // EXR is linear float: exact.
    let exr = d.join("g.exr");
    save_image(&exr, &px, w, h, 0.0).expect("write");
    let back = Image::load(&exr).expect("read");
    assert!(!back.eight_bit);
    assert_eq!(metrics(w, h, &back.pixels, &px).expect("same").rmse, 0.0);
}

#[test]
fn known_images_give_hand_computed_errors() {
    // Half the pixels of B differ from A by 0.25 in red only: squared error 0.0625 on 1 of
    // 6 channels of each pair of pixels, so RMSE = sqrt(0.0625 / 6).
    let d = folder("known");
    let (w, h) = (4, 2);
    let a = vec![Vec3::new(0.5, 0.25, 0.125); 8];
    let b: Vec<Vec3> = a
        .iter()
        .enumerate()
        .map(|(i, c)| if i % 2 == 0 { *c + Vec3::X * 0.25 } else { *c })
        .collect();
    let (pa, pb) = (d.join("a.exr"), d.join("b.exr"));
    save_image(&pa, &a, w, h, 0.0).expect("a");
    save_image(&pb, &b, w, h, 0.0).expect("b");
    let m = compare_to_reference(&Image::load(&pa).expect("a"), &Image::load(&pb).expect("b")).expect("ok");
    assert!((m.rmse - (0.0625f64 / 6.0).sqrt()).abs() < 1e-9, "{m:?}");
    assert!((m.max_abs_diff - 0.25).abs() < 1e-9);
    let want_rel = (0.0625 / (0.75f64 * 0.75 + 0.01)) / 6.0;
    assert!((m.rel_mse - want_rel).abs() < 1e-9, "{} vs {want_rel}", m.rel_mse);
    let psnr = m.psnr_db.expect("finite");
    assert!((psnr - 20.0 * (1.0 / m.rmse).log10()).abs() < 1e-9);

    // The command prints the same numbers and writes them as JSON.
    let json = d.join("m.json");
    let diff = d.join("diff.png");
    let o = glint(&[
        "compare",
        pa.to_str().expect("utf-8"),
        pb.to_str().expect("utf-8"),
        "--diff",
        diff.to_str().expect("utf-8"),
        "--json",
        json.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stdout).contains(&format!("RMSE {:.6}", m.rmse)),
        "{}",
        text(&o.stdout)
    );
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parse");
    assert!((v["rmse"].as_f64().expect("rmse") - m.rmse).abs() < 1e-12);
    assert!((v["rel_mse"].as_f64().expect("rel") - m.rel_mse).abs() < 1e-12);
    assert!((v["max_abs_diff"].as_f64().expect("max") - 0.25).abs() < 1e-9);
    // The heat map: the differing pixels at the top of the ramp, the others black-ish.
    let scale = v["diff_scale"].as_f64().expect("scale");
    assert!((scale - 0.2126 * 0.25).abs() < 1e-6, "{scale}");
    let map = image::open(&diff).expect("diff png").to_rgb8();
    assert_eq!(map.dimensions(), (w, h));
    assert_eq!(map.get_pixel(0, 0).0, glint::compare::ramp_color(1.0));
    assert_eq!(map.get_pixel(1, 0).0, glint::compare::ramp_color(0.0));
}

#[test]
fn identical_images_compare_to_zero() {
    let d = folder("same");
    let px = gradient(8, 8);
    let p = d.join("g.png");
    save_image(&p, &px, 8, 8, 0.0).expect("write");
    let json = d.join("m.json");
    let ps = p.to_str().expect("utf-8");
    let o = glint(&["compare", ps, ps, "--json", json.to_str().expect("utf-8")]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("RMSE 0.000000"), "{}", text(&o.stdout));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parse");
    assert_eq!(v["rmse"].as_f64(), Some(0.0));
    assert!(v["psnr_db"].is_null(), "infinite PSNR is null: {v}");
}

#[test]
fn errors_name_the_file_and_set_the_exit_code() {
    let d = folder("errors");
    let a = d.join("a.png");
    let b = d.join("b.png");
    save_image(&a, &gradient(8, 4), 8, 4, 0.0).expect("a");
    save_image(&b, &gradient(4, 8), 4, 8, 0.0).expect("b");
    let (sa, sb) = (a.to_str().expect("utf-8"), b.to_str().expect("utf-8"));
    let missing = d.join("missing.exr");
    let o = glint(&["compare", sa, missing.to_str().expect("utf-8")]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("missing.exr"), "{}", text(&o.stderr));
    let o = glint(&["compare", sa, sb]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("8x4") && text(&o.stderr).contains("4x8"),
        "{}",
        text(&o.stderr)
    );
    let o = glint(&["compare", sa]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("Usage: glint compare"), "{}", text(&o.stderr));
    let o = glint(&["compare", sa, "b.jpg"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("b.jpg"));
}

const SCENE: &str = "[camera]\nposition = [0.0, 1.0, 5.0]\nlook_at = [0.0, 1.0, 0.0]\n[render]\nwidth = 24\nheight = 16\nspp = 2\n\
[[materials]]\nname = \"grey\"\n[[lights]]\nkind = \"point\"\nposition = [2.0, 4.0, 3.0]\nintensity = 50.0\n\
[[objects]]\nkind = \"sphere\"\nmaterial = \"grey\"\ncenter = [0.0, 1.0, 0.0]\nradius = 1.0\n";

#[test]
fn render_against_a_reference_reports_its_rmse() {
    let d = folder("render");
    let scene = d.join("scene.toml");
    std::fs::write(&scene, SCENE).expect("scene");
    let s = scene.to_str().expect("utf-8");
    let reference = d.join("ref.exr");
    let o = glint(&["render", s, "-o", reference.to_str().expect("utf-8"), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    // The same render against its own EXR: exactly 0; printed, and in the statistics.
    let stats = d.join("stats.json");
    let out = d.join("out.png");
    let o = glint(&[
        "render",
        s,
        "-o",
        out.to_str().expect("utf-8"),
        "--reference",
        reference.to_str().expect("utf-8"),
        "--stats",
        stats.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("RMSE 0.000000"), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).expect("json")).expect("parse");
    assert_eq!(v["reference"]["rmse"].as_f64(), Some(0.0), "{v}");
    // More samples against the 2-spp reference: a nonzero error, equal to what `compare`
    // finds between the two files (both EXR, so nothing is quantised).
    let more = d.join("more.exr");
    let o = glint(&[
        "render",
        s,
        "-o",
        more.to_str().expect("utf-8"),
        "--spp",
        "16",
        "--reference",
        reference.to_str().expect("utf-8"),
        "--stats",
        stats.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).expect("json")).expect("parse");
    let rmse = v["reference"]["rmse"].as_f64().expect("rmse");
    let m = compare_to_reference(
        &Image::load(&more).expect("more"),
        &Image::load(&reference).expect("ref"),
    )
    .expect("ok");
    assert!(rmse > 0.0 && (rmse - m.rmse).abs() < 1e-12, "{rmse} vs {}", m.rmse);
    // A reference of another size fails before tracing, naming the file.
    let o = glint(&[
        "render",
        s,
        "-o",
        out.to_str().expect("utf-8"),
        "--width",
        "12",
        "--reference",
        reference.to_str().expect("utf-8"),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("ref.exr") && text(&o.stderr).contains("24x16"),
        "{}",
        text(&o.stderr)
    );
}
