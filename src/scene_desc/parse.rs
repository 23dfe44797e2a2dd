//! Reading and writing scene files. Writing is atomic: a temporary file beside the target,
//! flushed to disk, then renamed over it, so a crash never leaves a half-written scene.

use super::SceneDesc;
use super::error::SceneError;
use super::locate::location_of_offset;
use std::io::Read;
use std::path::Path;

/// Files above this size are refused before reading: no scene is that large, and reading a
/// multi-gigabyte file by mistake should not exhaust memory.
const MAX_SCENE_BYTES: u64 = 64 * 1024 * 1024;

/// Reads and parses a scene file. Relative mesh paths inside it are relative to its folder.
pub fn load_scene_file(path: &Path) -> Result<SceneDesc, SceneError> {
    parse_scene_str(&read_scene_text(path)?, path)
}

/// Reads a scene file's text, refusing what cannot be a scene before reading it: a folder, a
/// FIFO or device (reading would block or never end), an oversized file, non-UTF-8 bytes.
pub fn read_scene_text(path: &Path) -> Result<String, SceneError> {
    let io_err = |message: String| SceneError::Io {
        path: path.to_path_buf(),
        message,
    };
    let meta = std::fs::metadata(path).map_err(|e| io_err(format!("cannot open: {e}")))?;
    if meta.is_dir() {
        return Err(io_err("is a directory, not a scene file".into()));
    }
    if !meta.is_file() {
        return Err(io_err(
            "is not a regular file (a device, FIFO or socket), not a scene file".into(),
        ));
    }
    if meta.len() > MAX_SCENE_BYTES {
        return Err(io_err(format!(
            "file is {} bytes; a scene file is at most {MAX_SCENE_BYTES}",
            meta.len()
        )));
    }
    let mut bytes = Vec::new();
    // `take` bounds the read even if the file grows after the size check.
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_SCENE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| io_err(format!("cannot read: {e}")))?;
    if bytes.len() as u64 > MAX_SCENE_BYTES {
        return Err(io_err(format!("file is larger than {MAX_SCENE_BYTES} bytes")));
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = location_of_offset(&String::from_utf8_lossy(e.as_bytes()), e.utf8_error().valid_up_to());
        SceneError::Syntax {
            path: path.to_path_buf(),
            at: Some(at),
            message: "the file is not UTF-8 text (binary data?)".into(),
        }
    })
}

/// Parses scene text; `path` is only used in error messages.
pub fn parse_scene_str(text: &str, path: &Path) -> Result<SceneDesc, SceneError> {
    if text.trim().is_empty() {
        return Err(SceneError::Field {
            path: path.to_path_buf(),
            at: None,
            field: "camera".into(),
            message: "the scene file is empty; it needs at least a [camera] table".into(),
        });
    }
    let de = toml::Deserializer::parse(text).map_err(|e| SceneError::Syntax {
        path: path.to_path_buf(),
        at: e.span().map(|s| location_of_offset(text, s.start)),
        message: e.message().to_string(),
    })?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let field = e.path().to_string();
        let inner = e.into_inner();
        let at = inner
            .span()
            .map(|s| location_of_offset(text, s.start))
            .or_else(|| super::locate_field(text, &field));
        let mut message = inner.message().to_string();
        if let Some(h) = hint(&field, &message) {
            message = format!("{message} ({h})");
        }
        SceneError::Field {
            path: path.to_path_buf(),
            at,
            field: if field == "." { String::new() } else { field },
            message,
        }
    })
}

/// A fix for the mistakes serde's wording leaves unclear.
fn hint(field: &str, message: &str) -> Option<&'static str> {
    if message.contains("expected a sequence") && ["objects", "materials", "lights"].contains(&field) {
        return Some("write each entry as [[objects]], [[materials]] or [[lights]], with double brackets");
    }
    if message.contains("missing field `camera`") {
        return Some("every scene needs a [camera] table with `position` and `look_at`");
    }
    None
}

/// The TOML text of a scene description.
pub fn scene_to_toml(desc: &SceneDesc) -> String {
    // Serialising plain data with finite-or-not floats cannot fail for this schema; if it
    // ever did, an empty string would be caught by the loader on read-back.
    toml::to_string_pretty(desc).unwrap_or_default()
}

/// Writes `desc` to `path` atomically.
pub fn save_scene_file(desc: &SceneDesc, path: &Path) -> Result<(), SceneError> {
    let text = scene_to_toml(desc);
    crate::atomic_file::write_atomically(path, text.as_bytes()).map_err(|e| SceneError::Io {
        path: path.to_path_buf(),
        message: format!("cannot save: {e}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "[camera]\nposition = [0.0, 1.0, 5.0]\nlook_at = [0.0, 1.0, 0.0]\n";

    #[test]
    fn minimal_scene_gets_defaults() {
        let d = parse_scene_str(MINIMAL, Path::new("t.toml")).expect("parses");
        assert_eq!(d.camera.up, [0.0, 1.0, 0.0]);
        assert_eq!(d.render.width, 640);
        assert!(d.objects.is_empty());
    }

    #[test]
    fn unknown_key_names_line_and_field() {
        let text = format!("{MINIMAL}[[objects]]\nkind = \"sphere\"\nradiuss = 1.0\n");
        let e = parse_scene_str(&text, Path::new("t.toml")).expect_err("typo");
        let msg = e.to_string();
        assert!(msg.contains("t.toml:6"), "{msg}");
        assert!(msg.contains("objects[0]"), "{msg}");
        assert!(msg.contains("radiuss"), "{msg}");
    }

    #[test]
    fn wrong_type_names_field() {
        let text = MINIMAL.replace("[0.0, 1.0, 5.0]", "\"here\"");
        let e = parse_scene_str(&text, Path::new("t.toml")).expect_err("type");
        let msg = e.to_string();
        assert!(msg.contains("camera.position") && msg.contains(":2:"), "{msg}");
    }

    #[test]
    fn garbage_is_a_syntax_error() {
        let e = parse_scene_str("[camera\nposition = ", Path::new("g.toml")).expect_err("bad");
        assert!(matches!(e, SceneError::Syntax { .. }), "{e}");
        assert!(e.to_string().starts_with("g.toml:"));
    }

    #[test]
    fn round_trips_through_toml() {
        let text = format!(
            "{MINIMAL}[[materials]]\nname = \"m\"\nkind = \"blinn_phong\"\n[[objects]]\nkind = \"mesh\"\npath = \"a.obj\"\nscale = [1.0, 2.0, 3.0]\n[[objects]]\nkind = \"sphere\"\nmaterial = \"m\"\ncenter = [0.0, 0.0, 0.0]\nradius = 2.0\nscale = 2.0\n"
        );
        let d = parse_scene_str(&text, Path::new("t.toml")).expect("parses");
        let back = parse_scene_str(&scene_to_toml(&d), Path::new("t.toml")).expect("re-parses");
        assert_eq!(d, back);
    }
}
