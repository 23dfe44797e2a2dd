//! The ray-tree inspector against truth: the tree's total is the renderer's sample value bit
//! for bit and its ray counts are the tracer's; branch contributions add up to it; a mirror's
//! reflection ray obeys the reflection law, glass obeys Snell's law with F + T = 1 and the
//! exact Fresnel value; a blocked shadow ray names its blocker; a miss records the background.
//! And `glint inspect` prints and writes the same tree.

use glam::{DVec3, Vec3};
use glint::math::sampling::PixelSample;
use glint::scene::Scene;
use glint::scene_desc::parse_scene_str;
use glint::tracer::inspect::{RayNode, RayTree, SceneNames, inspect_pixel};
use glint::tracer::integrator::{Branch, RayKind, Skips, Tracer};
use glint::tracer::render::{RenderOptions, render_image, trace_sample};
use glint::tracer::{RayCounters, inspect::InspectError};
use std::path::Path;
use std::process::Command;

/// A floor, a mirror ball, a glass ball and a small blocker over the floor; a point light
/// right above the blocker, a soft sphere light and a directional sun.
const SCENE: &str = r#"
[camera]
position = [0.0, 1.6, 6.0]
look_at = [0.0, 0.7, 0.0]
vfov_deg = 45.0
[render]
width = 40
height = 30
spp = 2
max_depth = 6
background = [0.1, 0.2, 0.3]
[[materials]]
name = "floor"
kind = "blinn_phong"
albedo = [0.7, 0.6, 0.5]
specular = [0.2, 0.2, 0.2]
shininess = 30.0
[[materials]]
name = "mirror"
albedo = [0.5, 0.5, 0.5]
reflectivity = 0.9
[[materials]]
name = "glass"
transparency = 1.0
ior = 1.5
[[materials]]
name = "matte"
albedo = [0.3, 0.8, 0.3]
[[lights]]
name = "key"
kind = "point"
position = [0.0, 4.0, 2.0]
intensity = 40.0
[[lights]]
name = "soft"
kind = "sphere"
position = [3.0, 3.0, 3.0]
radius = 0.4
intensity = 20.0
[[lights]]
name = "sun"
kind = "directional"
direction = [-0.3, -1.0, -0.2]
intensity = 0.5
[[objects]]
name = "floor"
kind = "sphere"
material = "floor"
center = [0.0, -1000.0, 0.0]
radius = 1000.0
[[objects]]
name = "mirror ball"
kind = "sphere"
material = "mirror"
center = [-1.3, 0.8, 0.0]
radius = 0.8
[[objects]]
name = "glass ball"
kind = "sphere"
material = "glass"
center = [1.3, 0.8, 0.0]
radius = 0.8
[[objects]]
name = "blocker"
kind = "sphere"
material = "matte"
center = [0.0, 2.0, 2.0]
radius = 0.3
"#;

fn scene() -> (Scene, SceneNames) {
    let file = Path::new("ray_tree.toml");
    let desc = parse_scene_str(SCENE, file).unwrap_or_else(|e| panic!("{e}"));
    let s = Scene::from_toml_str(SCENE, file, ".".as_ref()).unwrap_or_else(|e| panic!("{e}"));
    (s, SceneNames::from_desc(&desc))
}

fn tree(s: &Scene, names: &SceneNames, x: u32, y: u32) -> RayTree {
    inspect_pixel(s, names, x, y, 0, Skips::default()).expect("inside the image")
}

/// The pixel a world point projects to.
fn pixel_of(s: &Scene, p: Vec3) -> (u32, u32) {
    let (fx, fy) = s.camera.project(p).expect("in front of the camera");
    (fx as u32, fy as u32)
}

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol * (1.0 + b.abs().max_element())
}

#[test]
fn tree_total_is_the_rendered_sample_bit_for_bit_and_contributions_add_up() {
    let (s, names) = scene();
    let film = render_image(&s, &RenderOptions::default(), &|_| {}).film;
    let base = Tracer::new(&s);
    let mut kinds_seen = [false; 4];
    for y in 0..s.settings.height {
        for x in 0..s.settings.width {
            let mut sum = DVec3::ZERO;
            for k in 0..s.settings.spp {
                let t = inspect_pixel(&s, &names, x, y, k, Skips::default()).expect("inside");
                let mut c = RayCounters::default();
                let l = trace_sample(&base, x, y, k, &mut c);
                let total = Vec3::from(t.radiance);
                assert_eq!(
                    total.to_array().map(f32::to_bits),
                    l.to_array().map(f32::to_bits),
                    "({x}, {y}) #{k}"
                );
                assert_eq!(t.root.radiance, t.radiance);
                let r = t.rays;
                assert_eq!(
                    (
                        r.primary as u64,
                        r.shadow as u64,
                        r.reflection as u64,
                        r.refraction as u64
                    ),
                    (c.primary, c.shadow, c.reflection, c.refraction),
                    "({x}, {y}) ray counts"
                );
                assert!(
                    close(t.leaf_sum(), total, 1e-4),
                    "({x}, {y}): leaves {} vs {total}",
                    t.leaf_sum()
                );
                // Each surface's radiance is its local term plus its weighted branches.
                for n in t.nodes() {
                    kinds_seen[n.kind as usize] = true;
                    if let Some(terms) = &n.terms {
                        let parts = Vec3::from(terms.local)
                            + Vec3::from(terms.mirror)
                            + Vec3::from(terms.dielectric_reflected)
                            + Vec3::from(terms.refracted);
                        assert!(
                            close(parts, Vec3::from(n.radiance), 1e-4),
                            "({x}, {y}) depth {}",
                            n.depth
                        );
                        let d_s = Vec3::from(terms.diffuse) + Vec3::from(terms.specular);
                        assert!(close(d_s, Vec3::from(terms.local), 1e-4));
                    }
                }
                sum += l.as_dvec3();
            }
            assert_eq!(film.pixel(x, y).sum, sum, "({x}, {y}): film accumulates these samples");
        }
    }
    assert_eq!(
        kinds_seen, [true; 4],
        "primary, shadow, reflection and refraction all occur"
    );
}

/// The first child of `n` on `branch`.
fn child(n: &RayNode, branch: Branch) -> &RayNode {
    n.children
        .iter()
        .find(|c| c.branch == branch)
        .unwrap_or_else(|| panic!("no {branch:?} child"))
}

#[test]
fn mirror_reflection_obeys_the_reflection_law() {
    let (s, names) = scene();
    let (x, y) = pixel_of(&s, Vec3::new(-1.3, 0.8, 0.8));
    let t = tree(&s, &names, x, y);
    let hit = t.root.hit.as_ref().expect("hits the ball");
    assert_eq!(
        (hit.object_name.as_str(), hit.material.as_str()),
        ("mirror ball", "mirror")
    );
    let r = child(&t.root, Branch::Mirror);
    assert_eq!(r.kind, RayKind::Reflection);
    let (n, d_in, d_r) = (
        Vec3::from(hit.shading_normal),
        Vec3::from(t.root.direction),
        Vec3::from(r.direction),
    );
    // On a sphere the shading normal is the radial direction.
    let radial = (Vec3::from(hit.point) - Vec3::new(-1.3, 0.8, 0.0)).normalize();
    assert!((n - radial).length() < 1e-5);
    // Angle of incidence = angle of reflection, in the plane of incidence.
    assert!((d_r.dot(n) - (-d_in).dot(n)).abs() < 1e-5);
    assert!(d_in.cross(n).dot(d_r).abs() < 1e-5);
    assert!((Vec3::from(r.origin) - Vec3::from(hit.point)).length() < 1e-4);
    assert_eq!(r.factor, 0.9);
    assert!(close(
        Vec3::from(t.root.terms.as_ref().expect("terms").mirror),
        0.9 * Vec3::from(r.radiance),
        1e-6
    ));
}

/// Exact unpolarised Fresnel reflectance, written independently of the tracer's.
fn fresnel(cos_i: f64, eta: f64) -> f64 {
    let sin_t2 = (1.0 - cos_i * cos_i) / (eta * eta);
    let cos_t = (1.0 - sin_t2).sqrt();
    let rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    0.5 * (rs * rs + rp * rp)
}

#[test]
fn glass_refraction_obeys_snell_and_fresnel_splits_into_f_plus_t_equals_one() {
    let (s, names) = scene();
    // Off-centre on the glass ball, so the angle of incidence is well away from 0.
    let (x, y) = pixel_of(&s, Vec3::new(1.3 + 0.5, 0.9, 0.6));
    let t = tree(&s, &names, x, y);
    let hit = t.root.hit.as_ref().expect("hits glass");
    assert_eq!(hit.object_name, "glass ball");
    assert!(hit.front_face);
    let d = t.root.dielectric.as_ref().expect("dielectric split");
    assert_eq!(d.eta, 1.5);
    assert_eq!(d.fresnel + d.transmittance, 1.0);
    assert!(!d.total_internal_reflection);
    let n = Vec3::from(hit.shading_normal);
    let (wi, wt) = (
        Vec3::from(t.root.direction),
        Vec3::from(child(&t.root, Branch::Refraction).direction),
    );
    let cos_i = (-wi).dot(n);
    assert!(cos_i < 0.95, "oblique incidence: cos {cos_i}");
    assert!((cos_i - d.cos_i).abs() < 1e-6);
    // Snell: sin(theta_i) = eta sin(theta_t), the refracted ray going into the ball, coplanar.
    let (sin_i, sin_t) = (wi.cross(n).length(), wt.cross(n).length());
    assert!((sin_i - 1.5 * sin_t).abs() < 1e-5, "{sin_i} vs 1.5 * {sin_t}");
    assert!(wt.dot(n) < 0.0);
    assert!(wi.cross(n).dot(wt).abs() < 1e-5);
    assert!((d.fresnel as f64 - fresnel(cos_i as f64, 1.5)).abs() < 1e-5);
    assert!((d.eta2_factor - 1.0 / 2.25).abs() < 1e-7);
    let refr = child(&t.root, Branch::Refraction);
    assert!((refr.factor - d.transmittance / 2.25).abs() < 1e-6);
    let refl = child(&t.root, Branch::DielectricReflection);
    assert_eq!(refl.factor, d.fresnel);
    // Inside the ball the refracted ray exits with eta = 1 / 1.5 at the back face.
    let inner = refr.hit.as_ref().expect("the ray crosses the ball");
    assert_eq!(inner.object_name, "glass ball");
    assert!(!inner.front_face);
    let di = refr.dielectric.as_ref().expect("exit split");
    assert!((di.eta - 1.0 / 1.5).abs() < 1e-7);
    assert_eq!(di.fresnel + di.transmittance, 1.0);
}

#[test]
fn blocked_shadow_ray_names_its_blocker() {
    let (s, names) = scene();
    // The floor point right below the blocker, whose light "key" is right above it.
    let below = Vec3::new(0.0, 0.0, 2.0);
    let (x, y) = pixel_of(&s, below);
    let t = tree(&s, &names, x, y);
    let hit = t.root.hit.as_ref().expect("hits the floor");
    assert_eq!(hit.object_name, "floor");
    let key = t
        .root
        .children
        .iter()
        .filter_map(|c| c.shadow.as_ref().map(|sh| (c, sh)))
        .find(|(_, sh)| sh.light_name == "key")
        .expect("a shadow ray toward key");
    assert_eq!(key.0.kind, RayKind::Shadow);
    assert!(key.1.traced && key.1.blocked);
    let b = key.1.blocker.as_ref().expect("names the blocker");
    assert_eq!(
        (b.object_name.as_str(), b.object, b.material.as_str()),
        ("blocker", 3, "matte")
    );
    // The blocker's bottom is at y = 1.7 above the floor point.
    assert!(
        (Vec3::from(b.point) - Vec3::new(0.0, 1.7, 2.0)).length() < 0.1,
        "{:?}",
        b.point
    );
    assert_eq!(key.0.radiance, [0.0; 3]);
    assert_eq!(key.1.diffuse, [0.0; 3]);
    // Segments: the blocked ray is drawn to the blocker, not the light.
    let seg = t.segments().into_iter().find(|g| g.blocked).expect("a blocked segment");
    assert!((seg.to - Vec3::from(b.point)).length() < 1e-6);
}

#[test]
fn miss_records_the_background() {
    let (s, names) = scene();
    let t = tree(&s, &names, 0, 0);
    assert!(t.root.hit.is_none());
    assert_eq!(t.root.background, Some([0.1, 0.2, 0.3]));
    assert_eq!(t.radiance, [0.1, 0.2, 0.3]);
    assert_eq!(t.rays.total(), 1);
    assert!(t.root.children.is_empty());
}

#[test]
fn pixels_outside_the_image_are_refused() {
    let (s, names) = scene();
    let e = inspect_pixel(&s, &names, 40, 0, 0, Skips::default()).expect_err("x = width");
    assert_eq!(
        e,
        InspectError::PixelOutside {
            x: 40,
            y: 0,
            width: 40,
            height: 30
        }
    );
    assert!(e.to_string().contains("40x30"));
    assert!(inspect_pixel(&s, &names, 0, 30, 0, Skips::default()).is_err());
}

#[test]
fn depth_limit_and_skips_are_noted() {
    let (mut s, names) = scene();
    s.settings.max_depth = 0;
    let (x, y) = pixel_of(&s, Vec3::new(-1.3, 0.8, 0.8));
    let t = tree(&s, &names, x, y);
    assert_eq!(t.rays.reflection, 0);
    assert!(
        t.root.notes.iter().any(|n| n.contains("max_depth 0")),
        "{:?}",
        t.root.notes
    );
    // With every skip off the tree still matches the tracer run the same way.
    let t = inspect_pixel(&s, &names, x, y, 1, Skips::NONE).expect("inside");
    let tracer = Tracer {
        skips: Skips::NONE,
        sample: PixelSample::default(),
        ..Tracer::new(&s)
    };
    let l = trace_sample(&tracer, x, y, 1, &mut RayCounters::default());
    assert_eq!(t.radiance, l.to_array());
}

fn folder(name: &str) -> std::path::PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("ray_tree").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("folder");
    d
}

fn glint(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_glint"))
        .args(args)
        .output()
        .expect("run glint")
}

#[test]
fn cli_prints_the_tree_and_writes_the_same_json() {
    let dir = folder("cli");
    let scene_path = dir.join("scene.toml");
    std::fs::write(&scene_path, SCENE).expect("scene");
    let json = dir.join("tree.json");
    let (s, names) = scene();
    let (x, y) = pixel_of(&s, Vec3::new(1.3 + 0.5, 0.9, 0.6));
    let pixel = format!("{x},{y}");
    let o = glint(&[
        "inspect",
        &scene_path.display().to_string(),
        "--pixel",
        &pixel,
        "--sample",
        "1",
        "--json",
        &json.display().to_string(),
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let want = inspect_pixel(&s, &names, x, y, 1, Skips::default()).expect("inside");
    assert_eq!(out, want.to_text());
    for needle in ["primary", "refraction", "Fresnel F", "glass ball", "shadow ->", "  "] {
        assert!(out.contains(needle), "'{needle}' missing from:\n{out}");
    }
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parses");
    assert_eq!(v["pixel"], serde_json::json!([x, y]));
    assert_eq!(v["sample"], 1);
    assert_eq!(v["root"]["kind"], "primary");
    assert_eq!(v["root"]["hit"]["object_name"], "glass ball");
    let f = v["root"]["dielectric"]["fresnel"].as_f64().expect("F");
    assert_eq!(f as f32, want.root.dielectric.as_ref().expect("split").fresnel);
    assert_eq!(v["rays"]["primary"], 1);
    assert_eq!(
        v["radiance"]
            .as_array()
            .expect("rgb")
            .iter()
            .map(|c| c.as_f64().expect("num") as f32)
            .collect::<Vec<_>>(),
        want.radiance.to_vec()
    );
}

#[test]
fn cli_rejects_bad_and_out_of_range_pixels() {
    let dir = folder("bad");
    let scene_path = dir.join("scene.toml");
    std::fs::write(&scene_path, SCENE).expect("scene");
    let p = scene_path.display().to_string();
    for (args, needle) in [
        (vec!["inspect", &p, "--pixel", "40,3"], "outside the 40x30 image"),
        (vec!["inspect", &p, "--pixel", "3,30"], "outside the 40x30 image"),
        (vec!["inspect", &p, "--pixel", "3"], "expected X,Y"),
        (vec!["inspect", &p, "--pixel", "-3,4"], "expected X,Y"),
        (vec!["inspect", &p], "--pixel <X,Y>"),
        (vec!["inspect", &p, "--pixel", "1,1", "--sample", "x"], "--sample"),
    ] {
        let o = glint(&args);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(needle), "{args:?}: '{needle}' missing from {e}");
        assert!(!e.contains("panicked"));
    }
    // A resolution override moves the bounds.
    let o = glint(&[
        "inspect", &p, "--pixel", "50,3", "--width", "64", "--height", "48", "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(o.stdout.is_empty());
    let o = glint(&["inspect", "/nonexistent/scene.toml", "--pixel", "1,1"]);
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn shadow_rays_aim_at_the_sampled_light_point() {
    let (s, names) = scene();
    let (x, y) = pixel_of(&s, Vec3::new(0.5, 0.0, 1.0));
    for k in 0..4 {
        let t = inspect_pixel(&s, &names, x, y, k, Skips::default()).expect("inside");
        let lights: Vec<_> = t
            .root
            .children
            .iter()
            .filter_map(|c| Some((c, c.shadow.as_ref()?)))
            .collect();
        assert_eq!(lights.len(), 3, "one shadow ray per light");
        for (node, sh) in lights {
            let d = Vec3::from(node.direction);
            match sh.light_name.as_str() {
                // On the sphere light's surface, a different point for each sample.
                "soft" => {
                    let p = Vec3::from(sh.light_point.expect("area light point"));
                    assert!(((p - Vec3::new(3.0, 3.0, 3.0)).length() - 0.4).abs() < 1e-4, "{p}");
                    assert!((d - (p - Vec3::from(node.origin)).normalize()).length() < 1e-4);
                    assert_eq!(sh.light_kind, "sphere");
                }
                "key" => {
                    let p = Vec3::from(sh.light_point.expect("point light"));
                    assert!((p - Vec3::new(0.0, 4.0, 2.0)).length() < 1e-5, "{p}");
                    assert_eq!(sh.light_kind, "point");
                }
                "sun" => {
                    assert!(sh.light_point.is_none());
                    assert!((d - Vec3::new(0.3, 1.0, 0.2).normalize()).length() < 1e-6);
                }
                other => panic!("unknown light {other}"),
            }
            // A lit light's share is f * E * cos: diffuse is albedo / pi of it.
            if sh.traced && !sh.blocked {
                let e = Vec3::from(sh.irradiance) * sh.cos_theta;
                let want = Vec3::new(0.7, 0.6, 0.5) * std::f32::consts::FRAC_1_PI * e;
                assert!(close(Vec3::from(sh.diffuse), want, 1e-5));
            }
        }
    }
}

/// The repository's mesh scenes (smooth and flat triangle meshes, MTL materials): every pixel's
/// tree at a small resolution is the renderer's sample, and names the mesh it hit.
#[test]
fn mesh_scenes_trees_match_the_renderer() {
    for file in ["scenes/default.toml", "scenes/cornell.toml"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
        let desc = glint::scene_desc::load_scene_file(&path).unwrap_or_else(|e| panic!("{e}"));
        let names = SceneNames::from_desc(&desc);
        let s = Scene::load(&path)
            .unwrap_or_else(|e| panic!("{e}"))
            .with_resolution(48, 36);
        let base = Tracer::new(&s);
        let mut triangles = 0;
        for y in 0..36 {
            for x in 0..48 {
                let t = inspect_pixel(&s, &names, x, y, 1, Skips::default()).expect("inside");
                let l = trace_sample(&base, x, y, 1, &mut RayCounters::default());
                assert_eq!(
                    t.radiance.map(f32::to_bits),
                    l.to_array().map(f32::to_bits),
                    "{file} ({x}, {y})"
                );
                assert!(close(t.leaf_sum(), l, 1e-4), "{file} ({x}, {y})");
                if let Some(h) = &t.root.hit
                    && h.primitive == "triangle"
                {
                    triangles += 1;
                    assert!(!h.object_name.is_empty() && !h.material.is_empty());
                    let (n, ng) = (Vec3::from(h.shading_normal), Vec3::from(h.geometric_normal));
                    assert!((n.length() - 1.0).abs() < 1e-4 && (ng.length() - 1.0).abs() < 1e-4);
                    // Both turned toward the camera ray.
                    assert!(ng.dot(Vec3::from(t.root.direction)) <= 0.0);
                }
            }
        }
        assert!(
            triangles > 100,
            "{file}: the meshes fill the view ({triangles} triangle hits)"
        );
    }
}

/// In path mode a sample is a chain of segments: the tree's total is the path's value bit for
/// bit, its shadow, bounce and primary counts are the tracer's, and the leaves (next-event
/// estimates and the emission each segment found, all weighted by the path's throughput) add
/// up to it.
#[test]
fn path_samples_are_chains_that_match_the_renderer() {
    for file in ["scenes/cornell_emissive.toml", "scenes/materials.toml"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
        let desc = glint::scene_desc::load_scene_file(&path).unwrap_or_else(|e| panic!("{e}"));
        let names = SceneNames::from_desc(&desc);
        let s = Scene::load(&path)
            .unwrap_or_else(|e| panic!("{e}"))
            .with_resolution(32, 24);
        let base = Tracer::new(&s);
        let (mut bounces, mut emitters) = (0, 0);
        for y in 0..24 {
            for x in 0..32 {
                for k in 0..2 {
                    let t = inspect_pixel(&s, &names, x, y, k, Skips::default()).expect("inside");
                    let mut c = RayCounters::default();
                    let l = trace_sample(&base, x, y, k, &mut c);
                    assert_eq!(
                        t.radiance.map(f32::to_bits),
                        l.to_array().map(f32::to_bits),
                        "{file} ({x}, {y}) #{k}"
                    );
                    assert!(
                        close(t.leaf_sum(), l, 1e-4),
                        "{file} ({x}, {y}): {} vs {l}",
                        t.leaf_sum()
                    );
                    let r = t.rays;
                    assert_eq!(
                        (r.primary as u64, r.shadow as u64, r.bounce as u64),
                        (c.primary, c.shadow, c.bounce),
                        "{file} ({x}, {y}) ray counts"
                    );
                    // A chain: every node has at most one bounce child, one depth deeper.
                    for n in t.nodes() {
                        let next: Vec<_> = n.children.iter().filter(|c| c.branch == Branch::Bounce).collect();
                        assert!(next.len() <= 1);
                        if let Some(b) = next.first() {
                            assert_eq!(b.depth, n.depth + 1);
                            bounces += 1;
                        }
                        for sh in n.children.iter().filter_map(|c| c.shadow.as_ref()) {
                            emitters += usize::from(sh.light_kind == "emitter" || sh.light_kind == "environment");
                        }
                    }
                }
            }
        }
        assert!(
            bounces > 500 && emitters > 500,
            "{file}: {bounces} bounces, {emitters} emitter estimates"
        );
    }
}
