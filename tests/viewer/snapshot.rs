//! A snapshot of the whole viewer UI rendered by egui_kittest through wgpu (Mesa lavapipe
//! where there is no GPU: `apt-get install mesa-vulkan-drivers libvulkan1`). A missing
//! adapter fails the test, loudly, unless `GLINT_SKIP_GPU=1` says to go without it.
//! Regenerate the reference with `UPDATE_SNAPSHOTS=1`.

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use egui_kittest::wgpu::WgpuTestRenderer;
use glint::viewer::{AppOptions, GlintApp};
use std::path::Path;
use std::time::Duration;

#[test]
fn whole_ui_snapshot_through_wgpu() {
    let renderer = match std::panic::catch_unwind(WgpuTestRenderer::new) {
        Ok(r) => r,
        Err(_) => {
            // CI sets GLINT_REQUIRE_ADAPTER=1, which never skips.
            let skip = std::env::var("GLINT_SKIP_GPU").is_ok_and(|v| v == "1")
                && !std::env::var("GLINT_REQUIRE_ADAPTER").is_ok_and(|v| v == "1");
            assert!(
                skip,
                "no wgpu adapter found: install Mesa's lavapipe (mesa-vulkan-drivers libvulkan1), \
                 or set GLINT_SKIP_GPU=1 to skip the UI snapshot"
            );
            eprintln!("note: no wgpu adapter; the UI snapshot is skipped (GLINT_SKIP_GPU=1)");
            return;
        }
    };
    // The default scene at 1 spp (quick); meshes resolve against the repository's assets.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("scenes/default.toml"))
        .expect("default scene")
        .replace("spp = 16", "spp = 1")
        .replace("../assets/", &format!("{}/assets/", root.display()));
    let dir = std::env::temp_dir().join("glint-snapshot");
    std::fs::create_dir_all(&dir).expect("temp dir");
    let scene = dir.join("default.toml");
    std::fs::write(&scene, text).expect("write scene");
    let ctx = egui::Context::default();
    let app = GlintApp::new(&ctx, Some(scene), AppOptions::default());
    let mut h = Harness::builder()
        .with_size(egui::vec2(1200.0, 760.0))
        .renderer(renderer)
        .build_ui_state(|ui, app: &mut GlintApp| app.frame_ui(ui), app);
    // The statistics panel is all timings (rays/s, ms per pass) that differ from run to run:
    // fold it before anything is measured, so neither its text nor the width it would give
    // the tools panel (and so the viewport's render size) depends on the machine's speed.
    h.step();
    h.get_by_label("Statistics").click();
    // The click takes effect in the next frame.
    h.step();
    // The first frame may already have shown a status row (a slow first frame, a fast
    // render) and widened the tools panel, whose width and scroll area remember it: forget
    // both, so the panels take their default widths and the viewport its size whatever the
    // timing.
    h.ctx.data_mut(|d| {
        d.remove_by_type::<egui::PanelState>();
        d.remove_by_type::<egui::scroll_area::State>();
    });
    let mut done = false;
    for _ in 0..30_000 {
        h.step();
        let a = h.state();
        if a.doc.scene_path.is_some() && a.render.status.as_ref().is_some_and(|s| s.converged) && !a.render.is_busy() {
            done = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(4));
    }
    assert!(done, "the default scene never converged");
    // The log's toasts fade with time and quote timings: clear them for a stable image.
    h.state_mut().log.entries.clear();
    for _ in 0..3 {
        h.step();
    }
    let image = h.render().expect("wgpu render");
    // The viewport is not blank: the rendered scene has many distinct colours.
    let mut colours: Vec<[u8; 4]> = image.pixels().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(colours.len() > 500, "only {} distinct colours in the UI", colours.len());
    // Status text and progress differ run to run (timings): compare loosely.
    let options = egui_kittest::SnapshotOptions::new()
        .threshold(2.0)
        .max_failed_pixels(6000);
    h.snapshot_options("viewer_ui", &options);
}
