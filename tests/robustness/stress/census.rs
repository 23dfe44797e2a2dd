//! The non-finite census. Every shipped scene (at reduced size) and the stress
//! scenes report `nonfinite_samples = 0`; the stress scenes are counted by their own tests
//! too, this gathers the shipped ones in one place.

use super::common::{record, render};
use glint::scene::Scene;
use serde_json::json;

#[test]
fn every_shipped_scene_is_finite() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut rows = serde_json::Map::new();
    let mut total = 0;
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .expect("scenes/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("toml"))
        .collect();
    paths.sort();
    assert!(!paths.is_empty());
    for p in paths {
        let s = Scene::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let mut s = s.with_resolution(96, 72);
        s.settings.spp = 2;
        let (img, c) = render(&s);
        let bad = c.nonfinite_samples + img.iter().filter(|v| !v.is_finite()).count() as u64;
        total += bad;
        let name = p.file_stem().and_then(|n| n.to_str()).unwrap_or("?").to_string();
        rows.insert(
            name,
            json!({"nonfinite_samples": c.nonfinite_samples, "rays": c.total_rays(), "wrong_side_fixes": c.wrong_side_fixes}),
        );
    }
    record("nonfinite_census", json!({"total_nonfinite": total, "scenes": rows}));
    assert_eq!(total, 0);
}
