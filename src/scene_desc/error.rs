//! The scene-file error type: every message names the file, the line and column where known,
//! and the field path (`objects[3].radius`).

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in a scene file something went wrong.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileLocation {
    /// 1-based line (u32 keeps [`SceneError`] small enough to return by value).
    pub line: u32,
    /// 1-based column, in characters.
    pub column: u32,
}

/// An error loading, validating or saving a scene.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneError {
    /// The file could not be read or written.
    Io { path: PathBuf, message: String },
    /// The text is not a TOML document.
    Syntax {
        path: PathBuf,
        at: Option<FileLocation>,
        message: String,
    },
    /// A field is missing, of the wrong type, unknown, or has a value out of range.
    Field {
        path: PathBuf,
        at: Option<FileLocation>,
        field: String,
        message: String,
    },
    /// A mesh file referenced by `field` could not be used.
    Mesh {
        path: PathBuf,
        /// Where the object's `path` key is in the scene file.
        at: Option<FileLocation>,
        field: String,
        mesh_path: PathBuf,
        line: Option<usize>,
        message: String,
    },
}

impl SceneError {
    /// The field path the error is about, if any.
    pub fn field(&self) -> Option<&str> {
        match self {
            SceneError::Field { field, .. } | SceneError::Mesh { field, .. } => Some(field),
            _ => None,
        }
    }
}

fn write_location(f: &mut fmt::Formatter<'_>, path: &Path, at: &Option<FileLocation>) -> fmt::Result {
    write!(f, "{}", path.display())?;
    if let Some(at) = at {
        write!(f, ":{}:{}", at.line, at.column)?;
    }
    Ok(())
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SceneError::Io { path, message } => write!(f, "{}: {message}", path.display()),
            SceneError::Syntax { path, at, message } => {
                write_location(f, path, at)?;
                write!(f, ": not a valid TOML scene: {message}")
            }
            SceneError::Field {
                path,
                at,
                field,
                message,
            } => {
                write_location(f, path, at)?;
                if field.is_empty() {
                    write!(f, ": {message}")
                } else {
                    write!(f, ": {field}: {message}")
                }
            }
            SceneError::Mesh {
                path,
                at,
                field,
                mesh_path,
                line,
                message,
            } => {
                write_location(f, path, at)?;
                write!(f, ": {field}: {}", mesh_path.display())?;
                if let Some(line) = line {
                    write!(f, ":{line}")?;
                }
                write!(f, ": {message}")
            }
        }
    }
}

impl std::error::Error for SceneError {}
