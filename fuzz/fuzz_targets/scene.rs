//! Scene text -> description -> validated scene -> a tiny render. Any panic is a bug; errors
//! are the expected answer to most inputs.

#![no_main]

use glint::scene::{SceneBuilder, SceneSource};
use glint::scene_desc::{parse_scene_str, scene_to_toml};
use glint::tracer::render::{RenderOptions, render_image};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let path = Path::new("fuzz/scene.toml");
    let Ok(mut desc) = parse_scene_str(text, path) else {
        return;
    };
    // Bound the work per input: sizes are validated before these clamps matter.
    desc.render.width = desc.render.width.min(4);
    desc.render.height = desc.render.height.min(3);
    desc.render.spp = desc.render.spp.min(1);
    desc.render.max_depth = desc.render.max_depth.min(8);
    let src = SceneSource::for_file(path, Some(text.to_string()));
    let Ok(scene) = SceneBuilder::default().build(&desc, &src) else {
        return;
    };
    let opts = RenderOptions {
        threads: 1,
        ..Default::default()
    };
    let out = render_image(&scene, &opts, &|_| {});
    assert!(
        out.film.linear_image().iter().all(|p| p.is_finite()),
        "non-finite pixel"
    );
    assert!(
        parse_scene_str(&scene_to_toml(&desc), path).is_ok(),
        "saved scene does not load"
    );
});
