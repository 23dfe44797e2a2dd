//! Files embedded in the binary so that an installed `glint`, run anywhere, can open the
//! default scene: the scene text and the meshes it references.

use std::path::Path;

/// The default scene's TOML text.
pub const DEFAULT_SCENE: &str = include_str!("../../scenes/default.toml");
/// The name shown for the embedded default scene.
pub const DEFAULT_SCENE_NAME: &str = "scenes/default.toml";

const EMBEDDED: &[(&str, &[u8])] = &[
    ("teapot.obj", include_bytes!("../../assets/teapot.obj")),
    ("floor.obj", include_bytes!("../../assets/floor.obj")),
];

/// The embedded bytes for a path whose file name is one of the embedded assets.
pub fn embedded_asset(path: &Path) -> Option<&'static [u8]> {
    let name = path.file_name()?.to_str()?;
    EMBEDDED.iter().find(|(n, _)| *n == name).map(|(_, b)| *b)
}
