//! Atomic file writing: a temporary file in the same folder, flushed to disk, then renamed
//! over the target, so a crash or a failed write never leaves a half-written file. Scenes,
//! images, statistics JSON and the viewer's recovery file are all saved through it.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically: temporary sibling, fsync, rename.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomically_with(path, |f| f.write_all(bytes))
}

/// Like [`write_atomically`], with the content produced by `write`. If `write` fails or
/// panics, the temporary file is removed and the target is untouched; if the process dies
/// mid-write, only the temporary file (`.NAME.PID.tmp` beside the target) is left.
pub fn write_atomically_with(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let tmp = temporary_path(path);
    let mut guard = RemoveOnDrop(Some(tmp.clone()));
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .open(&tmp)?;
    write(&mut f)?;
    f.flush()?;
    f.sync_all()?;
    drop(f);
    std::fs::rename(&tmp, path)?;
    guard.0 = None;
    // The rename is durable only once the folder's entry is on disk; failing to sync a folder
    // (some file systems refuse) does not undo the write.
    if let Ok(dir) = std::fs::File::open(parent_or_dot(path)) {
        let _ = dir.sync_all();
    }
    Ok(())
}

/// The temporary sibling [`write_atomically_with`] writes before renaming it over `path`.
pub fn temporary_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    parent_or_dot(path).join(format!(".{name}.{}.tmp", std::process::id()))
}

fn parent_or_dot(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Removes the temporary file on every early exit, error return and panic alike.
struct RemoveOnDrop(Option<PathBuf>);

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        if let Some(p) = self.0.take() {
            let _ = std::fs::remove_file(p);
        }
    }
}
