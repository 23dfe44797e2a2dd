//! The path integrator's identities and contracts: the white furnace, energy lost when the
//! depth limit is too small, emissive surfaces that emit from their front only, determinism
//! for any thread count, and the `integrator` key and its errors.

use super::support::{render, root, scene_from};
use glam::Vec3;

/// A white (albedo 1) Lambert teapot, concave where spout and handle meet the body, under a
/// constant sky of `sky`, seen whole.
fn furnace(sky: f32, max_depth: u32, spp: u32) -> String {
    format!(
        r#"
[camera]
position = [0.0, 2.0, 9.0]
look_at = [0.0, 1.2, 0.0]
vfov_deg = 30.0
[render]
width = 24
height = 18
spp = {spp}
integrator = "path"
max_depth = {max_depth}
[environment]
color = [{sky}, {sky}, {sky}]
[[materials]]
name = "white"
albedo = [1.0, 1.0, 1.0]
[[objects]]
kind = "mesh"
path = "teapot.obj"
material = "white"
"#
    )
}

/// Mean and standard error of the mean of the image's channels.
fn mean_and_error(img: &[Vec3]) -> (f64, f64) {
    let v: Vec<f64> = img.iter().flat_map(|c| [c.x, c.y, c.z]).map(f64::from).collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

#[test]
fn white_furnace_gives_the_sky_radiance() {
    // Every path ends in the sky, whatever it bounced off: each pixel's expectation is the
    // sky's radiance exactly. Russian roulette (from bounce 5) must not change the mean.
    let assets = root().join("assets");
    let img = render(&scene_from(&furnace(0.5, 64, 64), &assets), 0);
    let (mean, se) = mean_and_error(&img);
    eprintln!("furnace: mean {mean:.5} +- {se:.5} (sky 0.5)");
    assert!((mean - 0.5).abs() < 4.0 * se + 1e-4, "mean {mean} +- {se}");
    // Every pixel too, to its own noise: no pixel may be dark or bright by a bias.
    for (i, c) in img.iter().enumerate() {
        assert!(c.is_finite() && (c.x - 0.5).abs() < 0.2, "pixel {i}: {c}");
    }
}

#[test]
fn white_furnace_loses_energy_when_the_depth_limit_is_too_small() {
    // Direct light only: paths that need a second bounce to leave the concave parts are cut,
    // so the image is darker than the sky; the test above would see the same bias.
    let assets = root().join("assets");
    let img = render(&scene_from(&furnace(0.5, 0, 64), &assets), 0);
    let (mean, se) = mean_and_error(&img);
    eprintln!("furnace at depth 0: mean {mean:.5} +- {se:.5}");
    assert!(mean < 0.5 - 5.0 * se, "mean {mean} +- {se}");
}

#[test]
fn path_images_are_identical_for_1_2_and_3_threads() {
    for scene in ["scenes/cornell_emissive.toml", "scenes/materials.toml"] {
        let text = std::fs::read_to_string(root().join(scene)).expect("scene");
        let mut s = glint::scene::Scene::from_toml_str(&text, &root().join(scene), &root().join("scenes"))
            .unwrap_or_else(|e| panic!("{e}"))
            .with_resolution(40, 30);
        s.settings.spp = 3;
        let one = render(&s, 1);
        let bits = |img: &[Vec3]| {
            img.iter()
                .flat_map(|c| c.to_array().map(f32::to_bits))
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&one), bits(&render(&s, 2)), "{scene}: 1 vs 2 threads");
        assert_eq!(bits(&one), bits(&render(&s, 3)), "{scene}: 1 vs 3 threads");
    }
}

/// A white floor seen from above, lit only by an emissive square of `winding` facing down
/// (or up), 1 unit above it.
fn emissive_ceiling(facing_down: bool, integrator: &str) -> String {
    // (v2 - v1) x (v3 - v1) for "1 2 3" is +y: that order faces up.
    let (a, b) = if facing_down {
        ("1 3 2", "1 4 3")
    } else {
        ("1 2 3", "1 3 4")
    };
    let dir = std::env::temp_dir().join(format!("glint-emissive-{}-{facing_down}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let lamp = dir.join("lamp.obj");
    std::fs::write(
        &lamp,
        format!("v -0.5 1 -0.5\nv -0.5 1 0.5\nv 0.5 1 0.5\nv 0.5 1 -0.5\nf {a}\nf {b}\n"),
    )
    .expect("lamp");
    format!(
        r#"
[camera]
position = [0.0, 0.5, 0.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
vfov_deg = 2.0
[render]
width = 2
height = 2
spp = 4096
integrator = "{integrator}"
max_depth = 0
[[materials]]
name = "white"
albedo = [1.0, 1.0, 1.0]
[[materials]]
name = "lamp"
albedo = [0.0, 0.0, 0.0]
emission = [2.0, 2.0, 2.0]
[[objects]]
kind = "mesh"
path = "floor.obj"
material = "white"
scale = [40.0, 1.0, 40.0]
[[objects]]
kind = "mesh"
path = "{}"
material = "lamp"
"#,
        lamp.display()
    )
}

#[test]
fn an_emissive_square_lights_the_floor_below_in_both_integrators() {
    // Radiance of a white Lambert floor under a uniformly emitting square of side 1 at
    // height 1, straight below its centre: L = Le / pi * E-factor, with the unit square's
    // form factor to a point 1 below its centre, 4 * atan(1/(2 sqrt(1 + 1/4)) ... ) in closed
    // form: F = (2/pi) * [x/sqrt(1+x^2) atan(y/sqrt(1+x^2)) + y/sqrt(1+y^2) atan(x/sqrt(1+y^2))]
    // for a rectangle of half-sides x = y = 0.5 at distance 1 (four corner rectangles).
    let (x, y) = (0.5f64, 0.5f64);
    let corner = (x / (1.0 + x * x).sqrt() * (y / (1.0 + x * x).sqrt()).atan()
        + y / (1.0 + y * y).sqrt() * (x / (1.0 + y * y).sqrt()).atan())
        / (2.0 * std::f64::consts::PI);
    let want = 2.0 * 4.0 * corner;
    let assets = root().join("assets");
    for integrator in ["whitted", "path"] {
        let img = render(&scene_from(&emissive_ceiling(true, integrator), &assets), 0);
        let (mean, se) = mean_and_error(&img);
        eprintln!("{integrator}: floor radiance {mean:.5} +- {se:.5}, closed form {want:.5}");
        assert!(
            (mean - want).abs() < 4.0 * se + 2e-3 * want,
            "{integrator}: {mean} vs {want}"
        );
        // Turned over, the square emits upward and the floor is dark.
        let img = render(&scene_from(&emissive_ceiling(false, integrator), &assets), 0);
        assert!(
            img.iter().all(|c| c.max_element() == 0.0),
            "{integrator}: back side emits"
        );
    }
}

#[test]
fn bad_path_keys_name_the_field() {
    let assets = root().join("assets");
    let base = furnace(0.5, 4, 1);
    let cases = [
        (
            base.replace("integrator = \"path\"", "integrator = \"bidir\""),
            "integrator",
        ),
        (
            base.replace("albedo = [1.0, 1.0, 1.0]", "albedo = [1.0, 1.0, 1.0]\nroughness = 1.5"),
            "roughness",
        ),
        (
            base.replace(
                "albedo = [1.0, 1.0, 1.0]",
                "albedo = [1.0, 1.0, 1.0]\nemission = [1.0, -1.0, 0.0]",
            ),
            "emission",
        ),
        (
            base.replace("color = [0.5, 0.5, 0.5]", "color = [0.5, 0.5, 0.5]\nmap = \"sky.exr\""),
            "environment",
        ),
        (
            base.replace("color = [0.5, 0.5, 0.5]", "map = \"missing-sky.exr\""),
            "missing-sky.exr",
        ),
        (
            base.replace("color = [0.5, 0.5, 0.5]", "color = [0.5, 0.5, 0.5]\nintensity = -1.0"),
            "intensity",
        ),
        (
            base.replace("color = [0.5, 0.5, 0.5]", &format!("map = \"{}\"", garbage_map())),
            "garbage.exr",
        ),
    ];
    for (text, needle) in cases {
        // Errors name the scene file; an unreadable map is a warning naming the map file and
        // the field, and the sky is black.
        let (message, file) = match glint::scene::Scene::from_toml_str(&text, &assets.join("bad.toml"), &assets) {
            Err(e) => (e.to_string(), "bad.toml"),
            Ok(s) => {
                assert!(s.environment.as_ref().is_some_and(|e| e.eval(Vec3::Y) == Vec3::ZERO));
                (s.warnings.join("\n"), "environment.map")
            }
        };
        assert!(message.contains(needle), "{needle}: {message}");
        assert!(message.contains(file), "names {file}: {message}");
    }
}

/// A file named like an EXR that holds no image.
fn garbage_map() -> String {
    let dir = std::env::temp_dir().join(format!("glint-garbage-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("garbage.exr");
    std::fs::write(&path, b"v/1\x01not an exr at all").expect("write");
    path.display().to_string()
}

#[test]
fn a_radiance_hdr_map_lights_the_scene_as_its_texels_say() {
    // A 4x3 Radiance map: the top row 2.0, the rest 0.25 (exact in RGBE).
    let dir = std::env::temp_dir().join(format!("glint-hdr-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("sky.hdr");
    let texels: Vec<image::Rgb<f32>> = (0..12)
        .map(|i| image::Rgb(if i < 4 { [2.0; 3] } else { [0.25; 3] }))
        .collect();
    let file = std::fs::File::create(&path).expect("create");
    image::codecs::hdr::HdrEncoder::new(file)
        .encode(&texels, 4, 3)
        .expect("encode");
    let text = furnace(0.5, 4, 1).replace("color = [0.5, 0.5, 0.5]", &format!("map = \"{}\"", path.display()));
    let s = scene_from(&text, &root().join("assets"));
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let env = s.environment.as_ref().expect("the map");
    // Straight up reads row 0 and straight down the last row.
    assert!((env.eval(Vec3::Y).x - 2.0).abs() < 1e-5, "{}", env.eval(Vec3::Y));
    assert!((env.eval(Vec3::NEG_Y).x - 0.25).abs() < 1e-5);
    assert!(env.is_sampleable());
}

#[test]
fn adaptive_sampling_in_path_mode_is_deterministic_and_stops_pixels() {
    let assets = root().join("assets");
    let text = furnace(0.5, 8, 64).replace("max_depth = 8", "max_depth = 8\nadaptive_threshold = 0.05");
    assert!(text.contains("adaptive_threshold"));
    let s = scene_from(&text, &assets);
    let bits = |img: &[Vec3]| {
        img.iter()
            .flat_map(|c| c.to_array().map(f32::to_bits))
            .collect::<Vec<_>>()
    };
    let opts = |threads| glint::tracer::render::RenderOptions {
        threads,
        ..Default::default()
    };
    let one = glint::tracer::render::render_image(&s, &opts(1), &|_| {});
    let two = glint::tracer::render::render_image(&s, &opts(2), &|_| {});
    assert_eq!(bits(&one.film.linear_image()), bits(&two.film.linear_image()));
    let (_, taken) = one.film.sample_counts();
    let all = 64 * 24 * 18;
    eprintln!("adaptive path: {taken} of {all} samples");
    assert!(taken < all / 2, "the flat sky pixels stop early: {taken} of {all}");
}

#[test]
fn stats_json_counts_the_path_bounces() {
    let dir = super::support::scratch("path-stats");
    let stats = dir.join("stats.json");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_glint"))
        .args(["render", "scenes/default.toml", "-o"])
        .arg(dir.join("p.png"))
        .args([
            "--width",
            "32",
            "--height",
            "24",
            "--spp",
            "2",
            "--quiet",
            "--integrator",
            "path",
            "--stats",
        ])
        .arg(&stats)
        .current_dir(root())
        .status()
        .expect("run glint");
    assert!(status.success());
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).expect("stats")).expect("json");
    assert_eq!(v["integrator"], "path");
    let rays = &v["rays"];
    assert_eq!(rays["primary"], 32 * 24 * 2);
    assert!(rays["bounce"].as_u64().is_some_and(|b| b > 0), "{rays}");
    for key in ["shadow", "reflection", "refraction"] {
        assert!(rays.get(key).is_some(), "the existing key {key} stays");
    }
}
