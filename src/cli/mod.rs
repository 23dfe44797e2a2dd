//! The command line: `glint render SCENE -o OUT.png|OUT.exr [options]`, which runs the same
//! tracer code as the viewer, headless, and `glint compare` and `glint inspect`. Parsing is
//! clap's (see `args`).

mod args;
mod compare_cmd;
mod inspect_cmd;
mod render_cmd;

pub use args::{Command, RenderArgs, parse_args};
pub use compare_cmd::{CompareArgs, CompareJson, run_compare};
pub use inspect_cmd::{InspectArgs, run_inspect};
pub use render_cmd::{RenderStatsJson, run_render};

use std::fmt;

/// A command-line failure; the binary prints it and exits with status 2 (usage) or 1.
#[derive(Debug)]
pub enum CliError {
    Usage(String),
    /// Boxed: a scene error is large, and a `Result` should stay cheap to return.
    Scene(Box<crate::scene_desc::SceneError>),
    Output(String),
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            // Already worded and followed by the usage text, as clap renders it.
            CliError::Usage(m) => write!(f, "{}", m.trim_end()),
            CliError::Scene(e) => write!(f, "{e}"),
            CliError::Output(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for CliError {}

impl From<crate::scene_desc::SceneError> for CliError {
    fn from(e: crate::scene_desc::SceneError) -> Self {
        CliError::Scene(Box::new(e))
    }
}

impl CliError {
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Usage(_) => 2,
            _ => 1,
        }
    }
}
