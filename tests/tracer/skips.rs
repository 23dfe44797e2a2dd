//! Every shortcut the tracer takes is switchable, and switching it off must not change the
//! image (bit for bit), or only within the stated tolerance where the skip is approximate.
//! `cargo bench --bench skips` prints the time each one saves.

use glam::Vec3;
use glint::scene::{Scene, SceneBuilder, SceneSource};
use glint::scene_desc::{SceneDesc, Shading};
use glint::tracer::integrator::Skips;
use glint::tracer::render::{RenderOptions, render_image};
use std::path::Path;

fn default_desc(w: u32, h: u32, spp: u32) -> (SceneDesc, SceneSource) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.toml");
    let (mut d, s) = SceneSource::read(&path).expect("default scene");
    d.render.width = w;
    d.render.height = h;
    d.render.spp = spp;
    (d, s)
}

fn build(d: &SceneDesc, s: &SceneSource, disable_sphere_linear: bool) -> Scene {
    let mut b = SceneBuilder::default();
    b.disable_sphere_linear = disable_sphere_linear;
    b.build(d, s).expect("builds")
}

fn render(scene: &Scene, skips: Skips) -> (Vec<Vec3>, u64) {
    let out = render_image(
        scene,
        &RenderOptions {
            threads: 2,
            skips,
            ..RenderOptions::default()
        },
        &|_| {},
    );
    (out.film.linear_image(), out.counters.total_rays())
}

fn max_abs_diff(a: &[Vec3], b: &[Vec3]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (*x - *y).abs().max_element())
        .fold(0.0, f32::max)
}

#[test]
fn exact_skips_do_not_change_the_image() {
    let (d, s) = default_desc(96, 72, 2);
    let scene = build(&d, &s, false);
    let (base, base_rays) = render(&scene, Skips::default());
    for (name, skips) in [
        (
            "backfacing_shadow_rays",
            Skips {
                backfacing_shadow_rays: false,
                ..Skips::default()
            },
        ),
        (
            "zero_weight_branches",
            Skips {
                zero_weight_branches: false,
                ..Skips::default()
            },
        ),
    ] {
        let (img, rays) = render(&scene, skips);
        assert!(
            img == base,
            "{name}: image changed (max diff {})",
            max_abs_diff(&img, &base)
        );
        assert!(rays > base_rays, "{name}: switching the skip off must trace more rays");
    }
}

/// Rays leaving the floor (a planar mesh) do not test it: the same image bit for bit, with
/// the floor as shipped, tilted and moved, smooth-shaded with the terminator fix (whose
/// lifted shadow origins are tested as usual), a mirror, and glass (rays through the plane).
#[test]
fn rays_leaving_a_plane_skip_it_without_changing_the_image() {
    let (d, s) = default_desc(96, 72, 2);
    let floor_of = |d: &SceneDesc| -> usize {
        d.objects
            .iter()
            .position(|o| o.name.as_deref() == Some("floor"))
            .expect("floor")
    };
    type Edit = fn(&mut SceneDesc, usize);
    let variants: [(&str, Edit); 5] = [
        ("as shipped", |_, _| {}),
        ("tilted", |d, k| {
            d.objects[k].rotate_deg = Some([12.0, 30.0, -7.0]);
            d.objects[k].translate = Some([0.3, -0.2, 0.1]);
        }),
        ("smooth, terminator fix", |d, k| {
            d.objects[k].shading = Some(Shading::Smooth);
            d.objects[k].terminator_fix = Some(true);
        }),
        ("mirror", |d, k| {
            let m = d
                .materials
                .iter_mut()
                .find(|m| m.name == "floor")
                .expect("floor material");
            m.reflectivity = 0.9;
            d.objects[k].rotate_deg = Some([0.0, 0.0, 3.0]);
        }),
        ("glass", |d, k| {
            let m = d
                .materials
                .iter_mut()
                .find(|m| m.name == "floor")
                .expect("floor material");
            (m.reflectivity, m.transparency) = (0.0, 1.0);
            d.objects[k].translate = Some([0.0, 0.25, 0.0]);
        }),
    ];
    for (name, edit) in variants {
        let mut d = d.clone();
        let k = floor_of(&d);
        edit(&mut d, k);
        let scene = build(&d, &s, false);
        assert!(
            scene.geometry.instances.iter().any(|i| i.plane_normal.is_some()),
            "{name}: the floor is planar"
        );
        let off = Skips {
            plane_left_behind: false,
            ..Skips::default()
        };
        let (on, off) = (render(&scene, Skips::default()), render(&scene, off));
        assert!(
            on.0 == off.0,
            "{name}: image changed (max diff {})",
            max_abs_diff(&on.0, &off.0)
        );
        assert_eq!(on.1, off.1, "{name}: the skip changes no ray, only what a ray tests");
    }
}

/// The skip applies where it should: rays leaving the floor clearly to either side skip it,
/// and they get the same answer from the scene with and without it; rays leaving the
/// teapot or a sphere, or nearly parallel to the floor, skip nothing.
#[test]
fn which_rays_leave_a_plane_behind() {
    use glint::math::float::offset_ray_origin;
    use glint::math::ray::Ray;
    use glint::scene::geometry::{NO_INSTANCE, PrimRef};
    let (d, s) = default_desc(64, 48, 1);
    let scene = build(&d, &s, false);
    let g = &scene.geometry;
    let floor = g
        .instances
        .iter()
        .position(|i| i.plane_normal.is_some())
        .expect("planar floor") as u32;
    assert_eq!(
        g.instances.iter().filter(|i| i.plane_normal.is_some()).count(),
        1,
        "only the floor is planar"
    );
    let (mut skipped, mut kept) = (0, 0);
    for y in 0..48 {
        for x in 0..64 {
            let ray = scene.camera.generate_ray(x as f32 + 0.5, y as f32 + 0.5, (0.5, 0.5));
            let mut cost = Default::default();
            let Some(hit) = g.intersect(&ray, f32::INFINITY, &mut cost) else {
                continue;
            };
            let si = g.surface(&ray, &hit, |_| false);
            let ng = if si.ng.dot(ray.d) < 0.0 { si.ng } else { -si.ng };
            // Up to the sky, down through the surface, and grazing it.
            let lean = Vec3::new(0.3, 0.0, -0.2);
            for (w, clear) in [
                ((ng + lean).normalize(), true),
                ((-ng + lean).normalize(), true),
                ((lean + 1e-6 * ng).normalize(), false),
            ] {
                let leaving = Ray::new(offset_ray_origin(si.p, si.p_error, ng, w), w);
                let skip = match hit.prim {
                    PrimRef::Triangle(i) => g.plane_left_behind(g.instance_index(i) as u32, ng, w, w),
                    PrimRef::Sphere(_) => NO_INSTANCE,
                };
                let on_floor = matches!(hit.prim, PrimRef::Triangle(i) if g.instance_index(i) as u32 == floor);
                assert_eq!(skip == floor, on_floor && clear, "pixel ({x}, {y}), w {w}");
                assert!(skip == floor || skip == NO_INSTANCE);
                let mut c = Default::default();
                assert_eq!(
                    g.intersect_skipping(&leaving, f32::INFINITY, &mut c, skip),
                    g.intersect(&leaving, f32::INFINITY, &mut c),
                    "pixel ({x}, {y})"
                );
                assert_eq!(g.occluded_skipping(&leaving, 50.0, skip), g.occluded(&leaving, 50.0));
                if skip == floor {
                    skipped += 1;
                } else {
                    kept += 1;
                }
            }
        }
    }
    assert!(
        skipped > 1000 && kept > 1000,
        "{skipped} rays skipped the floor, {kept} did not"
    );
}

#[test]
fn contribution_cutoff_is_within_tolerance() {
    // Approximate: a cut branch carries throughput < min_contribution (1e-4), so it can
    // change a pixel by at most that times the radiance it would have brought back.
    let (d, s) = default_desc(96, 72, 2);
    let scene = build(&d, &s, false);
    let (base, _) = render(&scene, Skips::default());
    let (img, _) = render(
        &scene,
        Skips {
            contribution_cutoff: false,
            ..Skips::default()
        },
    );
    let diff = max_abs_diff(&img, &base);
    assert!(diff < 2e-3, "max diff {diff}");
}

#[test]
fn spheres_without_a_bvh_give_the_same_image() {
    let (d, s) = default_desc(96, 72, 2);
    let linear = build(&d, &s, false);
    let bvh = build(&d, &s, true);
    assert!(linear.geometry.spheres_linear && !bvh.geometry.spheres_linear);
    assert!(render(&linear, Skips::default()).0 == render(&bvh, Skips::default()).0);
}

/// A scene of a few mesh instances tests them one by one, each after its world box, instead
/// of walking the top level: the same image bit for bit (the default scene: floor and
/// teapot; and with the teapot copied, four instances).
#[test]
fn instances_without_the_top_level_give_the_same_image() {
    let (d, s) = default_desc(96, 72, 2);
    let mut four = d.clone();
    let teapot = four
        .objects
        .iter()
        .find(|o| o.name.as_deref() == Some("teapot"))
        .expect("teapot")
        .clone();
    for (i, x) in [-1.2f64, 1.2].into_iter().enumerate() {
        let mut copy = teapot.clone();
        copy.name = Some(format!("teapot {i}"));
        copy.translate = Some([x, 0.4, 1.6]);
        four.objects.push(copy);
    }
    for (name, d) in [("default", d), ("four instances", four)] {
        let linear = build(&d, &s, false);
        let mut b = SceneBuilder::default();
        b.disable_instance_linear = true;
        let tree = b.build(&d, &s).expect("builds");
        assert!(linear.geometry.instances_linear && !tree.geometry.instances_linear);
        assert!(linear.geometry.instances.len() <= glint::scene::geometry::LINEAR_INSTANCES);
        let (a, b) = (render(&linear, Skips::default()).0, render(&tree, Skips::default()).0);
        assert!(a == b, "{name}: image changed (max diff {})", max_abs_diff(&a, &b));
    }
}

#[test]
fn flat_planar_mesh_skips_interpolation_within_rounding() {
    // The floor is planar: its interpolated normals equal the face normal up to rounding,
    // so flat shading (no interpolation) must give the smooth image to within float noise.
    let (mut d, s) = default_desc(96, 72, 1);
    let floor = d
        .objects
        .iter_mut()
        .find(|o| o.name.as_deref() == Some("floor"))
        .expect("floor");
    floor.shading = Some(Shading::Flat);
    let flat = render(&build(&d, &s, false), Skips::default()).0;
    let floor = d
        .objects
        .iter_mut()
        .find(|o| o.name.as_deref() == Some("floor"))
        .expect("floor");
    floor.shading = Some(Shading::Smooth);
    let smooth = render(&build(&d, &s, false), Skips::default()).0;
    let diff = max_abs_diff(&flat, &smooth);
    assert!(diff < 1e-4, "max diff {diff}");
}

#[test]
fn adaptive_sampling_off_is_uniform_and_on_stays_close() {
    let (mut d, s) = default_desc(64, 48, 32);
    let uniform = render_image(&build(&d, &s, false), &RenderOptions::default(), &|_| {});
    d.render.adaptive_threshold = 0.02;
    d.render.adaptive_min_spp = 4;
    let adaptive = render_image(&build(&d, &s, false), &RenderOptions::default(), &|_| {});
    let (u_min, u_total) = uniform.film.sample_counts();
    let (_, a_total) = adaptive.film.sample_counts();
    assert_eq!(u_min, 32);
    assert!(a_total < u_total, "adaptive must stop some pixels early");
    // Stopped pixels had a relative standard error below 2%; the image stays within a few
    // percent of display range of the uniform one.
    let (a, u) = (adaptive.film.linear_image(), uniform.film.linear_image());
    let rmse = (a
        .iter()
        .zip(&u)
        .map(|(x, y)| (*x - *y).length_squared() as f64)
        .sum::<f64>()
        / (3 * a.len()) as f64)
        .sqrt();
    assert!(rmse < 0.02, "rmse {rmse}");
}

/// Untransformed meshes walked through one merged BVH (`geometry::Merged`) give the image of
/// walking them one by one, on every shipped scene (path-traced, textured, glTF with cut-outs
/// and single-sided cards, which fall back to the one-by-one walk) and on a room of walls
/// around transformed copies. A hit is the same triangle test on the same vertices either
/// way; only a tie between two triangles at exactly the same distance could be reported
/// differently, and none of these images has one that shows.
#[test]
fn merged_untransformed_meshes_render_like_meshes_walked_one_by_one() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shipped = [
        "default",
        "cornell",
        "cornell_emissive",
        "textured",
        "gltf_teapot",
        "gltf_materials",
        "materials",
    ];
    let read = |name: &str| {
        let file = root.join("scenes").join(format!("{name}.toml"));
        let (mut d, s) = SceneSource::read(&file).unwrap_or_else(|e| panic!("{e}"));
        (d.render.width, d.render.height, d.render.spp) = (96, 72, 2);
        d.render.adaptive_threshold = 0.0;
        (d, s)
    };
    let mut cases: Vec<(String, SceneDesc, SceneSource)> = shipped
        .iter()
        .map(|n| {
            let (d, s) = read(n);
            (n.to_string(), d, s)
        })
        .collect();
    // The Cornell room with six turned and moved copies of its block (more than the linear
    // limit, so the rest go through their own top level), and again with the white material
    // single-sided (a hit rule on merged walls: every mesh is walked one by one).
    let (mut room, s) = read("cornell_emissive");
    let block = room
        .objects
        .iter()
        .find(|o| o.name.as_deref() == Some("block"))
        .cloned()
        .expect("block");
    for i in 0..6 {
        let mut copy = block.clone();
        copy.name = Some(format!("block {i}"));
        copy.translate = Some([0.3 * i as f64 - 0.8, 0.05 * i as f64, -0.2]);
        copy.rotate_deg = Some([0.0, 15.0 * i as f32, 0.0]);
        copy.scale = Some(glint::scene_desc::Scale::Uniform(0.3));
        room.objects.push(copy);
    }
    let mut culled = room.clone();
    culled.materials[0].double_sided = Some(false);
    cases.push(("room with copies".into(), room, s.clone()));
    cases.push(("room, single-sided walls".into(), culled, s));
    let mut merged_scenes = 0;
    for (name, d, s) in &cases {
        let merged = SceneBuilder::default().build(d, s).expect("builds");
        let mut b = SceneBuilder::default();
        b.disable_instance_merge = true;
        let one_by_one = b.build(d, s).expect("builds");
        let k = (0..merged.geometry.instances.len())
            .filter(|&k| merged.geometry.is_merged(k))
            .count();
        merged_scenes += usize::from(k >= 2);
        let (a, b) = (
            render(&merged, Skips::default()).0,
            render(&one_by_one, Skips::default()).0,
        );
        assert!(a == b, "{name}: image changed (max diff {})", max_abs_diff(&a, &b));
    }
    assert!(merged_scenes >= 3, "only {merged_scenes} scenes merged any meshes");
}
