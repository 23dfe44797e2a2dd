//! The `glint` binary: `glint render ...` renders headless; anything else opens the viewer.

use glint::cli::{CliError, Command, parse_args, run_compare, run_render};

/// Prints a failure: a usage error as clap words it (`error: ...` and the usage), anything
/// else after the program's name.
fn report(e: &CliError) -> i32 {
    match e {
        CliError::Usage(_) => eprintln!("{e}"),
        _ => eprintln!("glint: {e}"),
    }
    e.exit_code()
}

fn main() {
    let code = match parse_args(std::env::args().skip(1)) {
        Err(e) => report(&e),
        Ok(Command::Help(text) | Command::Completions(text)) => {
            print!("{text}");
            0
        }
        Ok(Command::Render(a)) => match run_render(&a) {
            Ok(_) => 0,
            Err(e) => report(&e),
        },
        Ok(Command::Compare(a)) => match run_compare(&a) {
            Ok(_) => 0,
            Err(e) => report(&e),
        },
        Ok(Command::Inspect(a)) => match glint::cli::run_inspect(&a) {
            Ok(_) => 0,
            Err(e) => report(&e),
        },
        Ok(Command::Viewer { scene }) => run_viewer(scene),
    };
    std::process::exit(code);
}

#[cfg(feature = "gui")]
fn run_viewer(scene: Option<std::path::PathBuf>) -> i32 {
    match glint::viewer::run(scene) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("glint: {e}");
            1
        }
    }
}

#[cfg(not(feature = "gui"))]
fn run_viewer(_scene: Option<std::path::PathBuf>) -> i32 {
    eprintln!("glint: this build has no viewer (built without the `gui` feature); use `glint render`");
    2
}
