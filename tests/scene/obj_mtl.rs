//! The shipped OBJ/MTL assets load: the Cornell box (quads, odd comments and blank lines,
//! MTL colours) and the bunny (no normals).

use glint::scene::Scene;
use glint::scene::obj::load_obj_file;
use std::path::Path;

fn asset(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join(name)
}

#[test]
fn cornell_box_quads_are_triangulated_and_mtl_colours_reach_materials() {
    let mesh = load_obj_file(&asset("cornell_box.obj")).expect("cornell box loads");
    // 17 quads in use (the front wall's face is commented out in the file) -> 34 triangles.
    let quads = std::fs::read_to_string(asset("cornell_box.obj"))
        .expect("read")
        .lines()
        .filter(|l| l.trim_start().starts_with("f "))
        .count();
    assert_eq!(mesh.triangles.len(), 2 * quads);
    let red = mesh.materials.iter().find(|m| m.name == "red").expect("red material");
    assert_eq!(red.albedo, [1.0, 0.0, 0.0]);
    assert!(mesh.warnings.is_empty(), "{:?}", mesh.warnings);
    // Through a scene without a material override, the MTL colours are what shading uses.
    let scene = Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell.toml")).expect("scene");
    let names: Vec<&str> = scene.materials.iter().map(|m| m.name.as_str()).collect();
    assert!(names.iter().any(|n| n.ends_with(":green")), "{names:?}");
    let green = scene
        .materials
        .iter()
        .find(|m| m.name.ends_with(":green"))
        .expect("green");
    assert_eq!(green.albedo.to_array(), [0.0, 1.0, 0.0]);
}

#[test]
fn bunny_loads_without_normals() {
    let mesh = load_obj_file(&asset("stanford-bunny.obj")).expect("bunny loads");
    assert_eq!(mesh.triangles.len(), 69451);
    assert!(mesh.normals.is_empty());
    assert!(mesh.normal_indices.iter().all(Option::is_none));
}
