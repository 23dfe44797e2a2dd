//! Smooth-shading artefacts on coarse meshes.
//! - Reflected and refracted rays whose shading-normal direction would leave on the wrong side
//!   of the geometric surface: how many need bending (a figure), and how many still leave on
//!   the wrong side after the bend (must be 0).
//! - The shadow terminator: pixels a coarse smooth sphere's shading normal says are lit, but
//!   that come out shadowed by the mesh itself, with and without the opt-in `terminator_fix`.

use super::common::{Rng, asset_dir, build_scene, icosphere, record, write_obj};
use glam::Vec3;
use glint::math::Ray;
use glint::scene::Scene;
use glint::scene::geometry::TraversalCost;
use glint::tracer::integrator::{dielectric_split, reflected_direction};
use glint::tracer::{RayCounters, Tracer, render_image};
use serde_json::json;

fn coarse_sphere_scene(levels: u32, material: &str, fix: Option<bool>, light_dir: [f32; 3]) -> Scene {
    let (p, t) = icosphere(levels);
    let obj = write_obj(&format!("coarse{levels}.obj"), &p, None, &t);
    let fix = fix.map_or(String::new(), |b| format!("terminator_fix = {b}\n"));
    let toml = format!(
        r#"
[camera]
position = [0.0, 0.0, 3.2]
look_at = [0.0, 0.0, 0.0]
vfov_deg = 45.0
[render]
width = 128
height = 128
spp = 1
max_depth = 6
[[materials]]
name = "matte"
albedo = [0.8, 0.8, 0.8]
[[materials]]
name = "mirror"
albedo = [0.0, 0.0, 0.0]
reflectivity = 1.0
[[materials]]
name = "glass"
albedo = [0.0, 0.0, 0.0]
transparency = 1.0
ior = 1.5
[[lights]]
kind = "directional"
direction = [{:?}, {:?}, {:?}]
intensity = 3.0
[[objects]]
kind = "mesh"
path = "{}"
material = "{material}"
shading = "smooth"
{fix}
"#,
        light_dir[0],
        light_dir[1],
        light_dir[2],
        obj.display()
    );
    build_scene(&toml, &asset_dir())
}

#[test]
fn secondary_rays_never_leave_on_the_wrong_side() {
    let mut rows = serde_json::Map::new();
    let mut still_wrong = 0u64;
    for levels in [0u32, 1, 2] {
        let scene = coarse_sphere_scene(levels, "matte", None, [-1.0, 0.0, 0.0]);
        let g = &scene.geometry;
        let mut rng = Rng::new(7 + levels as u64);
        let (mut hits, mut refl_fix, mut refr_fix, mut refr_n) = (0u64, 0u64, 0u64, 0u64);
        for _ in 0..100_000 {
            // Rays from all around, aimed near the sphere: many grazing.
            let o = (rng.dir() * 3.0).as_vec3();
            let target = (rng.in_ball() * 1.05).as_vec3();
            let d = (target - o).normalize();
            let ray = Ray::new(o, d);
            let mut cost = TraversalCost::default();
            let Some(hit) = g.intersect(&ray, f32::INFINITY, &mut cost) else {
                continue;
            };
            hits += 1;
            let si = g.surface(&ray, &hit, |_| true);
            let wo = -d;
            let (ng, n) = if wo.dot(si.ng) >= 0.0 {
                (si.ng, si.n)
            } else {
                (-si.ng, -si.n)
            };
            let (wr, fixed) = reflected_direction(wo, n, ng);
            refl_fix += fixed as u64;
            if wr.dot(ng) <= 0.0 || !wr.is_finite() {
                still_wrong += 1;
            }
            for eta in [1.5f32, 1.0 / 1.5] {
                let (wt, fixed, _) = dielectric_split(wo, n, ng, eta, true);
                refr_fix += fixed as u64;
                if let Some(wt) = wt {
                    refr_n += 1;
                    if wt.dot(ng) >= 0.0 || !wt.is_finite() {
                        still_wrong += 1;
                    }
                }
            }
        }
        // The same figure from the renderer's own counter, on a mirror and a glass version.
        let mut rendered = serde_json::Map::new();
        for m in ["mirror", "glass"] {
            let s = coarse_sphere_scene(levels, m, None, [-1.0, 0.0, 0.0]);
            let c = render_image(&s, &Default::default(), &|_| {}).counters;
            rendered.insert(
                m.into(),
                json!({"wrong_side_fixes": c.wrong_side_fixes,
                       "fraction": c.wrong_side_fixes as f64 / (c.reflection + c.refraction).max(1) as f64,
                       "nonfinite_samples": c.nonfinite_samples}),
            );
        }
        rows.insert(
            format!("icosphere{levels}_{}tris", g.triangle_count()),
            json!({"hits": hits, "reflected_bent_fraction": refl_fix as f64 / hits.max(1) as f64,
                   "refracted_bent_fraction": refr_fix as f64 / (2 * hits).max(1) as f64,
                   "refracted_rays": refr_n, "render_counters": rendered}),
        );
    }
    record(
        "wrong_side_rays",
        json!({"leaving_on_wrong_side_after_fix": still_wrong, "meshes": rows}),
    );
    assert_eq!(
        still_wrong, 0,
        "secondary rays left on the wrong side of the geometric surface"
    );
}

/// Per-pixel comparison of a coarse smooth Lambert sphere with its shading-normal truth:
/// `albedo / pi * E * max(0, n . l)` with n the interpolated normal (no shadowing: the sphere
/// the normals describe is convex). Returns (dark fraction, missing energy fraction, pixels).
fn terminator_figures(scene: &Scene, light_dir: Vec3) -> (f64, f64, u64) {
    let g = &scene.geometry;
    let tracer = Tracer::new(scene);
    let l = -light_dir.normalize();
    let (mut lit, mut dark, mut want, mut got) = (0u64, 0u64, 0f64, 0f64);
    for y in 0..scene.settings.height {
        for x in 0..scene.settings.width {
            let ray = scene.camera.generate_ray(x as f32 + 0.5, y as f32 + 0.5, (0.5, 0.5));
            let mut cost = TraversalCost::default();
            let Some(hit) = g.intersect(&ray, f32::INFINITY, &mut cost) else {
                continue;
            };
            let si = g.surface(&ray, &hit, |_| true);
            let n = if (-ray.d).dot(si.ng) >= 0.0 { si.n } else { -si.n };
            let expected = 0.8 / std::f64::consts::PI * 3.0 * n.dot(l).max(0.0) as f64;
            // Only pixels clearly facing the light by their shading normal.
            if n.dot(l) < 0.05 {
                continue;
            }
            let mut c = RayCounters::default();
            let r = tracer.radiance(&ray, 0, Vec3::ONE, &mut c).x as f64;
            lit += 1;
            want += expected;
            got += r.min(expected);
            if r < 0.5 * expected {
                dark += 1;
            }
        }
    }
    (dark as f64 / lit.max(1) as f64, 1.0 - got / want.max(1e-30), lit)
}

#[test]
fn shadow_terminator_with_and_without_the_fix() {
    let light = [-1.0f32, -0.2, 0.3];
    let mut rows = serde_json::Map::new();
    let mut checks = Vec::new();
    for levels in [0u32, 1, 2] {
        let default = coarse_sphere_scene(levels, "matte", None, light);
        let off = coarse_sphere_scene(levels, "matte", Some(false), light);
        let on = coarse_sphere_scene(levels, "matte", Some(true), light);
        let (d0, e0, n0) = terminator_figures(&default, Vec3::from(light));
        let (d_off, e_off, _) = terminator_figures(&off, Vec3::from(light));
        let (d_on, e_on, _) = terminator_figures(&on, Vec3::from(light));
        // Off by default: the flag left out renders the same bits as `false`.
        let a = render_image(&default, &Default::default(), &|_| {}).film.linear_image();
        let b = render_image(&off, &Default::default(), &|_| {}).film.linear_image();
        checks.push((levels, a == b, d_on <= d_off && e_on <= e_off, e_off));
        rows.insert(
            format!("icosphere{levels}_{}tris", default.geometry.triangle_count()),
            json!({"lit_pixels": n0, "dark_fraction_default": d0, "missing_energy_default": e0,
                   "dark_fraction_fix": d_on, "missing_energy_fix": e_on}),
        );
    }
    record("shadow_terminator", serde_json::Value::Object(rows));
    for (levels, same, better, e_off) in checks {
        assert!(same, "icosphere{levels}: terminator_fix is not off by default");
        assert!(better, "icosphere{levels}: the terminator fix made it worse");
        assert!(e_off > 0.0, "icosphere{levels}: no terminator artefact to measure");
    }
}

/// The `terminator_fix` key: saved back unchanged, refused on spheres, absent by default.
#[test]
fn terminator_fix_key_round_trips() {
    use glint::scene_desc::{parse_scene_str, scene_to_toml};
    let path = asset_dir().join("key.toml");
    let text = "[camera]\nposition = [0.0, 0.0, 3.0]\nlook_at = [0.0, 0.0, 0.0]\n[[objects]]\nkind = \"mesh\"\npath = \"x.obj\"\nshading = \"smooth\"\nterminator_fix = true\n";
    let desc = parse_scene_str(text, &path).expect("parse");
    assert_eq!(desc.objects[0].terminator_fix, Some(true));
    let saved = scene_to_toml(&desc);
    assert!(saved.contains("terminator_fix = true"), "{saved}");
    assert_eq!(parse_scene_str(&saved, &path).expect("reparse"), desc);
    let plain = parse_scene_str(&text.replace("terminator_fix = true\n", ""), &path).expect("parse");
    assert!(!scene_to_toml(&plain).contains("terminator_fix"));
    let sphere = "[camera]\nposition = [0.0, 0.0, 3.0]\nlook_at = [0.0, 0.0, 0.0]\n[[materials]]\nname = \"m\"\n[[objects]]\nkind = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\nmaterial = \"m\"\nterminator_fix = true\n";
    let desc = parse_scene_str(sphere, &path).expect("parse");
    let src = glint::scene::SceneSource {
        file: path.clone(),
        base_dir: asset_dir(),
        text: Some(sphere.into()),
    };
    let err = glint::scene::SceneBuilder::default()
        .build(&desc, &src)
        .expect_err("spheres have no terminator");
    assert!(err.to_string().contains("terminator_fix"), "{err}");
}
