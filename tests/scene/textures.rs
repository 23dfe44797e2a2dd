//! Diffuse textures (`albedo_texture`, MTL `map_Kd`) against truth: a textured quad that
//! exactly fills a pinhole view maps pixel centres to known texture coordinates, so every
//! rendered pixel is checked against an independent bilinear interpolation of the decoded
//! texels (sRGB decoded by the IEC formula here, not by the renderer's table). Also: wrap
//! modes, EXR (linear) and 16-bit textures, the sphere's latitude-longitude mapping turning
//! with the object, MTL texture paths, and the fallback to the albedo when a file is missing.

use glam::{Vec2, Vec3};
use glint::scene::Scene;
use glint::tracer::render::{RenderOptions, render_image};
use std::path::{Path, PathBuf};

/// 4x4 sRGB texels, rows top to bottom, all different so any mix-up shows.
const TEXELS: [[u8; 3]; 16] = [
    [255, 0, 0],
    [0, 255, 0],
    [0, 0, 255],
    [255, 255, 255],
    [10, 20, 30],
    [200, 100, 50],
    [60, 180, 90],
    [128, 128, 128],
    [255, 255, 0],
    [0, 255, 255],
    [255, 0, 255],
    [40, 40, 40],
    [90, 10, 200],
    [250, 200, 150],
    [5, 5, 5],
    [170, 220, 30],
];
const SIZE: u32 = 64;

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target/test-scratch/textures")
        .join(name);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn write_png(path: &Path) {
    let mut img = image::RgbImage::new(4, 4);
    for (i, t) in TEXELS.iter().enumerate() {
        img.put_pixel(i as u32 % 4, i as u32 / 4, image::Rgb(*t));
    }
    img.save(path).expect("write png");
}

fn srgb_decode(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The oracle: bilinear interpolation of `texel(x, y)` (linear) at `uv`, texel centres at
/// (i + 0.5) / n, v up, with repeat or clamp at the borders.
fn bilinear(texel: &dyn Fn(i64, i64) -> Vec3, n: (i64, i64), uv: Vec2, repeat: bool) -> Vec3 {
    let x = uv.x as f64 * n.0 as f64 - 0.5;
    let y = (1.0 - uv.y as f64) * n.1 as f64 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
    let wrap = |i: i64, n: i64| if repeat { i.rem_euclid(n) } else { i.clamp(0, n - 1) };
    let t = |dx: i64, dy: i64| texel(wrap(x0 as i64 + dx, n.0), wrap(y0 as i64 + dy, n.1));
    let top = t(0, 0) * (1.0 - fx) + t(1, 0) * fx;
    let bottom = t(0, 1) * (1.0 - fx) + t(1, 1) * fx;
    top * (1.0 - fy) + bottom * fy
}

fn srgb_texel(x: i64, y: i64) -> Vec3 {
    Vec3::from(TEXELS[(y * 4 + x) as usize].map(srgb_decode))
}

/// A camera at z = 1 looking at the origin with a 90 degree field of view sees exactly the
/// square [-1, 1]^2 of the z = 0 plane, so pixel (x, y) looks at uv ((x+.5)/64, 1-(y+.5)/64).
fn quad_scene(dir: &Path, material_extra: &str, view: &str, spp: u32) -> Scene {
    try_quad_scene(dir, material_extra, view, spp).unwrap_or_else(|e| panic!("{e}"))
}

fn try_quad_scene(dir: &Path, material_extra: &str, view: &str, spp: u32) -> Result<Scene, String> {
    std::fs::write(
        dir.join("quad.obj"),
        "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n",
    )
    .expect("obj");
    let text = format!(
        r#"
[camera]
position = [0.0, 0.0, 1.0]
look_at = [0.0, 0.0, 0.0]
vfov_deg = 90.0
[render]
width = {SIZE}
height = {SIZE}
spp = {spp}
view = "{view}"
[[materials]]
name = "t"
albedo = [0.25, 0.5, 0.75]
{material_extra}
[[lights]]
kind = "directional"
direction = [0.0, 0.0, -1.0]
intensity = 3.0
[[objects]]
kind = "mesh"
path = "quad.obj"
material = "t"
"#
    );
    Scene::from_toml_str(&text, &dir.join("t.toml"), dir).map_err(|e| e.to_string())
}

fn render(scene: &Scene) -> Vec<Vec3> {
    render_image(scene, &RenderOptions::default(), &|_| {})
        .film
        .linear_image()
}

fn pixel_uv(x: u32, y: u32) -> Vec2 {
    Vec2::new((x as f32 + 0.5) / SIZE as f32, 1.0 - (y as f32 + 0.5) / SIZE as f32)
}

/// Largest per-channel error between the image and `want(uv)` over every pixel.
fn max_error(img: &[Vec3], want: &dyn Fn(Vec2) -> Vec3) -> f32 {
    let mut worst = 0.0f32;
    for y in 0..SIZE {
        for x in 0..SIZE {
            let got = img[(y * SIZE + x) as usize];
            worst = worst.max((got - want(pixel_uv(x, y))).abs().max_element());
        }
    }
    worst
}

// Tolerance: each pixel averages 16 jittered samples of a function that is bilinear over the
// pixel (texel centres fall on pixel boundaries), so the error is the slope times how far the
// samples' mean sits from the pixel centre: under 1e-3 of the texel contrast here.
const TOL: f32 = 2e-3;

#[test]
fn textured_quad_matches_bilinear_texels_pixel_for_pixel() {
    let dir = scratch("quad");
    write_png(&dir.join("tex.png"));
    let scene = quad_scene(&dir, "albedo_texture = \"tex.png\"", "albedo", 16);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let img = render(&scene);
    let err = max_error(&img, &|uv| bilinear(&srgb_texel, (4, 4), uv, true));
    assert!(err < TOL, "albedo view differs from the texels by {err}");

    // Shaded: a Lambert quad facing a directional light of E = 3 gives albedo / pi * E.
    let scene = quad_scene(&dir, "albedo_texture = \"tex.png\"", "shaded", 16);
    let img = render(&scene);
    let err = max_error(&img, &|uv| {
        bilinear(&srgb_texel, (4, 4), uv, true) * 3.0 * std::f32::consts::FRAC_1_PI
    });
    assert!(err < TOL, "shaded image differs from albedo/pi*E by {err}");
}

#[test]
fn clamp_scale_and_offset_change_the_lookup() {
    let dir = scratch("wrap");
    write_png(&dir.join("tex.png"));
    let scene = quad_scene(
        &dir,
        "albedo_texture = \"tex.png\"\ntexture_wrap = \"clamp\"",
        "albedo",
        16,
    );
    let err = max_error(&render(&scene), &|uv| bilinear(&srgb_texel, (4, 4), uv, false));
    assert!(err < TOL, "clamp: {err}");
    // The border column blends with the opposite edge under repeat, not under clamp.
    let repeat = bilinear(&srgb_texel, (4, 4), pixel_uv(0, 40), true);
    let clamp = bilinear(&srgb_texel, (4, 4), pixel_uv(0, 40), false);
    assert!((repeat - clamp).abs().max_element() > 0.05, "{repeat} {clamp}");

    // Tiled twice and shifted a quarter: uv' = uv * 2 + 0.25 (texel centres stay on pixel
    // boundaries, so the same tolerance holds).
    let extra = "albedo_texture = \"tex.png\"\ntexture_scale = [2.0, 2.0]\ntexture_offset = [0.25, 0.25]";
    let scene = quad_scene(&dir, extra, "albedo", 16);
    let err = max_error(&render(&scene), &|uv| {
        bilinear(&srgb_texel, (4, 4), uv * 2.0 + Vec2::splat(0.25), true)
    });
    assert!(err < 2.0 * TOL, "scale/offset: {err}");
}

#[test]
fn exr_textures_are_linear_and_16_bit_pngs_are_srgb() {
    let dir = scratch("formats");
    let linear = |x: i64, y: i64| Vec3::new(x as f32 * 0.3, y as f32 * 0.25, 0.9 - 0.1 * (x + y) as f32);
    let mut exr = image::Rgb32FImage::new(4, 4);
    for y in 0..4 {
        for x in 0..4 {
            exr.put_pixel(x, y, image::Rgb(linear(x as i64, y as i64).to_array()));
        }
    }
    image::DynamicImage::ImageRgb32F(exr)
        .save(dir.join("tex.exr"))
        .expect("exr");
    let scene = quad_scene(&dir, "albedo_texture = \"tex.exr\"", "albedo", 16);
    let err = max_error(&render(&scene), &|uv| bilinear(&linear, (4, 4), uv, true));
    assert!(err < TOL, "exr: {err}");

    let code = |x: i64, y: i64| [(x * 20000) as u16, (y * 21000) as u16, 65535 - (x * y * 4000) as u16];
    let mut png16 = image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::new(4, 4);
    for y in 0..4 {
        for x in 0..4 {
            png16.put_pixel(x, y, image::Rgb(code(x as i64, y as i64)));
        }
    }
    png16.save(dir.join("tex16.png")).expect("png16");
    let decode16 = |c: u16| {
        let c = c as f32 / 65535.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let scene = quad_scene(&dir, "albedo_texture = \"tex16.png\"", "albedo", 16);
    let err = max_error(&render(&scene), &|uv| {
        bilinear(&|x, y| Vec3::from(code(x, y).map(decode16)), (4, 4), uv, true)
    });
    assert!(err < TOL, "16-bit png: {err}");
}

#[test]
fn a_missing_or_broken_texture_warns_and_falls_back_to_the_albedo() {
    let dir = scratch("missing");
    std::fs::write(dir.join("broken.png"), b"not a png at all").expect("write");
    for file in ["nope.png", "broken.png"] {
        let scene = quad_scene(&dir, &format!("albedo_texture = \"{file}\""), "albedo", 1);
        let w = scene.warnings.join("\n");
        assert!(w.contains(file) && w.contains("materials[0]"), "{w}");
        let img = render(&scene);
        assert!(
            img.iter()
                .all(|p| (*p - Vec3::new(0.25, 0.5, 0.75)).abs().max_element() < 1e-6)
        );
    }
    // An empty path or a non-finite scale is a scene error naming the field.
    let bad = try_quad_scene(&dir, "albedo_texture = \" \"", "albedo", 1).expect_err("empty path");
    assert!(bad.contains("materials[0].albedo_texture"), "{bad}");
    let extra = "albedo_texture = \"x.png\"\ntexture_scale = [1.0, nan]";
    let bad = try_quad_scene(&dir, extra, "albedo", 1).expect_err("nan");
    assert!(bad.contains("materials[0].texture_scale"), "{bad}");
}

#[test]
fn mtl_map_kd_is_found_relative_to_the_mtl_file() {
    let dir = scratch("mtl");
    std::fs::create_dir_all(dir.join("mats/img")).expect("dirs");
    write_png(&dir.join("mats/img/tex.png"));
    std::fs::write(
        dir.join("mats/q.mtl"),
        "newmtl tex\nKd 0.1 0.1 0.1\nmap_Kd img\\tex.png\n",
    )
    .expect("mtl");
    std::fs::write(
        dir.join("mtlquad.obj"),
        "mtllib mats/q.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
         usemtl tex\nf 1/1 2/2 3/3 4/4\n",
    )
    .expect("obj");
    let text = format!(
        "[camera]\nposition = [0.0, 0.0, 1.0]\nlook_at = [0.0, 0.0, 0.0]\nvfov_deg = 90.0\n\
         [render]\nwidth = {SIZE}\nheight = {SIZE}\nspp = 16\nview = \"albedo\"\n\
         [[objects]]\nkind = \"mesh\"\npath = \"mtlquad.obj\"\n"
    );
    let scene = Scene::from_toml_str(&text, &dir.join("m.toml"), &dir).unwrap_or_else(|e| panic!("{e}"));
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let err = max_error(&render(&scene), &|uv| bilinear(&srgb_texel, (4, 4), uv, true));
    assert!(err < TOL, "map_Kd: {err}");
}

#[test]
fn a_textured_mesh_without_texcoords_warns() {
    let dir = scratch("novt");
    write_png(&dir.join("tex.png"));
    std::fs::write(dir.join("plain.obj"), "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nf 1 2 3\n").expect("obj");
    let text = "[camera]\nposition = [0.0, 0.0, 1.0]\nlook_at = [0.0, 0.0, 0.0]\n\
                [[materials]]\nname = \"t\"\nalbedo_texture = \"tex.png\"\n\
                [[objects]]\nkind = \"mesh\"\npath = \"plain.obj\"\nmaterial = \"t\"\n";
    let scene = Scene::from_toml_str(text, &dir.join("n.toml"), &dir).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        scene
            .warnings
            .iter()
            .any(|w| w.contains("objects[0]") && w.contains("texture coordinates")),
        "{:?}",
        scene.warnings
    );
}

/// A sphere's texture follows the object's rotation: head-on the camera sees u = 0.5; turned
/// 90 degrees about y it sees u = 0.25 (the point that faced -x).
#[test]
fn sphere_texture_coordinates_turn_with_the_object() {
    let dir = scratch("sphere");
    // 4x1 texture: the lookup at v = 0.5 only blends along u.
    let cols: [[u8; 3]; 4] = [[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]];
    let mut img = image::RgbImage::new(4, 1);
    for (x, c) in cols.iter().enumerate() {
        img.put_pixel(x as u32, 0, image::Rgb(*c));
    }
    img.save(dir.join("bands.png")).expect("png");
    let col = |x: usize| Vec3::from(cols[x].map(srgb_decode));
    for (rotate, want) in [(0.0, (col(1) + col(2)) * 0.5), (90.0, (col(0) + col(1)) * 0.5)] {
        let text = format!(
            "[camera]\nposition = [0.0, 0.0, 5.0]\nlook_at = [0.0, 0.0, 0.0]\nvfov_deg = 10.0\n\
             [render]\nwidth = 33\nheight = 33\nspp = 16\nview = \"albedo\"\n\
             [[materials]]\nname = \"b\"\nalbedo_texture = \"bands.png\"\n\
             [[objects]]\nkind = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\nmaterial = \"b\"\n\
             rotate_deg = [0.0, {rotate}, 0.0]\n"
        );
        let scene = Scene::from_toml_str(&text, &dir.join("s.toml"), &dir).unwrap_or_else(|e| panic!("{e}"));
        let img = render(&scene);
        let centre = img[16 * 33 + 16];
        // The centre pixel spans about 0.3 degrees of longitude: u varies by 1e-3 across it.
        assert!(
            (centre - want).abs().max_element() < 0.01,
            "rotate {rotate}: {centre} vs {want}"
        );
    }
    let uv = glint::scene::geometry::sphere_uv;
    assert_eq!(uv(Vec3::Z), Vec2::new(0.5, 0.5));
    assert!((uv(Vec3::X) - Vec2::new(0.75, 0.5)).length() < 1e-6);
    assert!((uv(Vec3::Y) - Vec2::new(0.5, 1.0)).length() < 1e-6);
}

#[test]
fn the_shipped_textured_scene_finds_its_textures() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/textured.toml");
    let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let textured: Vec<&str> = scene
        .materials
        .iter()
        .filter(|m| m.albedo_map.is_some())
        .map(|m| m.name.as_str())
        .collect();
    assert_eq!(textured, ["spot", "globe", "floor"]);
    // Spot's file coordinates reach the geometry: every one of its triangles has them.
    let with_uv: usize = (scene.geometry.instances.iter())
        .map(|i| i.blas.tri_uv.iter().filter(|t| t[0].is_finite()).count())
        .sum();
    assert_eq!(with_uv, 5856 + 2);
}

/// Hostile texture files are warnings, never panics or huge allocations: a PNG header that
/// claims 100000 x 100000 texels (a decompression bomb), an empty file, a directory, a device.
#[test]
fn hostile_texture_files_warn_without_decoding() {
    let dir = scratch("hostile");
    let mut bomb = b"\x89PNG\r\n\x1a\n".to_vec();
    let ihdr: Vec<u8> = [
        &b"IHDR"[..],
        &100_000u32.to_be_bytes(),
        &100_000u32.to_be_bytes(),
        &[8, 2, 0, 0, 0],
    ]
    .concat();
    bomb.extend((13u32).to_be_bytes());
    bomb.extend(&ihdr);
    bomb.extend(crc32(&ihdr).to_be_bytes());
    // A token IDAT (an empty zlib stream) and IEND: a complete-looking file.
    for chunk in [
        &[&b"IDAT"[..], &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01]].concat(),
        &b"IEND".to_vec(),
    ] {
        bomb.extend((chunk.len() as u32 - 4).to_be_bytes());
        bomb.extend(chunk);
        bomb.extend(crc32(chunk).to_be_bytes());
    }
    std::fs::write(dir.join("bomb.png"), &bomb).expect("write");
    std::fs::write(dir.join("empty.png"), b"").expect("write");
    std::fs::create_dir_all(dir.join("folder.png")).expect("dir");
    let cases = [
        ("bomb.png", "100000"),
        ("empty.png", "empty.png"),
        ("folder.png", "not a regular file"),
        ("/dev/zero", "not a regular file"),
    ];
    for (file, says) in cases {
        let scene = quad_scene(&dir, &format!("albedo_texture = \"{file}\""), "albedo", 1);
        let w = scene.warnings.join("\n");
        assert!(w.contains(file) && w.contains(says), "{file}: {w}");
        assert!(scene.materials[0].albedo_map.is_none());
    }
}

/// CRC-32 (IEEE) for the PNG chunk above; bitwise, as this test needs a single chunk.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}
