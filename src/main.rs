//! The `glint` binary: `glint render ...` renders headless; anything else opens the viewer.

use glint::cli::{Command, USAGE, parse_args, run_compare, run_render};

fn main() {
    let code = match parse_args(std::env::args().skip(1)) {
        Err(e) => {
            eprintln!("glint: {e}");
            e.exit_code()
        }
        Ok(Command::Help) => {
            println!("{USAGE}");
            0
        }
        Ok(Command::Render(a)) => match run_render(&a) {
            Ok(_) => 0,
            Err(e) => {
                eprintln!("glint: {e}");
                e.exit_code()
            }
        },
        Ok(Command::Compare(a)) => match run_compare(&a) {
            Ok(_) => 0,
            Err(e) => {
                eprintln!("glint: {e}");
                e.exit_code()
            }
        },
        Ok(Command::Inspect(a)) => match glint::cli::run_inspect(&a) {
            Ok(_) => 0,
            Err(e) => {
                eprintln!("glint: {e}");
                e.exit_code()
            }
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
