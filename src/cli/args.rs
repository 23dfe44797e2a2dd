//! Argument parsing for `glint`, with clap's derive API: every subcommand has `--help`,
//! errors name the flag and the value ("invalid value '0' for '--spp <N>': 0 is not in
//! 1..=4294967295"), and `glint completions SHELL` prints a completion script. Values are
//! checked here (ranges, finite numbers, image extensions), so a run never starts with a bad
//! option.

use super::CliError;
use super::compare_cmd::CompareArgs;
use super::inspect_cmd::InspectArgs;
use crate::image_io::ImageFormat;
use crate::scene_desc::Integrator;
use crate::tracer::views::View;
use clap::{CommandFactory, Parser, Subcommand};
use std::path::PathBuf;

/// Examples shown under `glint --help`.
const EXAMPLES: &str = "Examples:
  glint                                   open the viewer on scenes/default.toml
  glint scenes/cornell.toml               open a scene; glint model.glb (or .gltf, .obj) opens a model, framed and lit
  glint render SCENE.toml -o OUT.png      render headless (.png sRGB 8-bit, .exr linear float)
  glint compare A.exr B.exr --diff D.png  RMSE, relMSE, PSNR of A against the reference B
  glint inspect SCENE.toml --pixel 120,80 the ray tree of one pixel's sample
  glint completions bash > glint.bash     a shell completion script

Exit status: 0 success, 1 a scene, mesh, image or output problem, 2 a command-line mistake.";

#[derive(Parser, Debug)]
#[command(
    name = "glint",
    version,
    about = "An interactive ray-traced scene viewer, and its headless renderer",
    args_conflicts_with_subcommands = true,
    after_help = EXAMPLES
)]
struct Cli {
    /// Scene file (.toml) or model (.obj, .gltf, .glb) to open in the viewer [default:
    /// scenes/default.toml, else the built-in default scene]
    #[arg(value_name = "SCENE")]
    scene: Option<PathBuf>,
    #[command(subcommand)]
    command: Option<Sub>,
}

#[derive(Subcommand, Debug)]
enum Sub {
    /// Render a scene (or a model, framed and lit) to a PNG or EXR file, headless
    Render(RenderArgs),
    /// Measure an image against a reference: RMSE, relMSE, PSNR, the largest difference, a heat map
    Compare(CompareArgs),
    /// Print the ray tree of one camera sample of one pixel
    Inspect(InspectArgs),
    /// Print a shell completion script for glint
    Completions {
        /// bash, elvish, fish, powershell or zsh
        shell: clap_complete::Shell,
    },
}

/// What to do.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    Viewer {
        scene: Option<PathBuf>,
    },
    Render(RenderArgs),
    Compare(CompareArgs),
    Inspect(InspectArgs),
    /// Help or version text, for standard output (exit status 0).
    Help(String),
    /// A completion script for standard output.
    Completions(String),
}

/// Options of `glint render`.
#[derive(clap::Args, Clone, Debug, Default, PartialEq)]
pub struct RenderArgs {
    /// Scene file (.toml) or model (.obj, .gltf, .glb)
    #[arg(value_name = "SCENE")]
    pub scene: PathBuf,
    /// Output image: .png (sRGB 8-bit) or .exr (linear float)
    #[arg(short, long, value_name = "FILE", value_parser = image_path)]
    pub output: PathBuf,
    /// Image width in pixels [default: the scene's [render]]
    #[arg(long, allow_negative_numbers = true, value_name = "W", value_parser = clap::value_parser!(u32).range(1..))]
    pub width: Option<u32>,
    /// Image height in pixels [default: the scene's [render]]
    #[arg(long, allow_negative_numbers = true, value_name = "H", value_parser = clap::value_parser!(u32).range(1..))]
    pub height: Option<u32>,
    /// Samples per pixel
    #[arg(long, allow_negative_numbers = true, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: Option<u32>,
    /// Render threads [default: all cores; the image is the same for any count]
    #[arg(long, allow_negative_numbers = true, value_name = "T", value_parser = thread_count)]
    pub threads: Option<usize>,
    /// Sample sequence seed
    #[arg(long, allow_negative_numbers = true, value_name = "S")]
    pub seed: Option<u64>,
    /// Display exposure in stops, in [-40, 40] (PNG and EXR)
    #[arg(long = "exposure", value_name = "EV", allow_negative_numbers = true, value_parser = exposure)]
    pub exposure_ev: Option<f32>,
    /// Adaptive sampling threshold (relative error; 0 = off)
    #[arg(long = "adaptive", allow_negative_numbers = true, value_name = "T", value_parser = non_negative)]
    pub adaptive_threshold: Option<f32>,
    /// Samples before adaptive sampling may stop a pixel (>= 1)
    #[arg(long, allow_negative_numbers = true, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub adaptive_min_spp: Option<u32>,
    /// A pixel stops only with its neighbours within R pixels (0-8)
    #[arg(long, allow_negative_numbers = true, value_name = "R", value_parser = clap::value_parser!(u32).range(0..=8))]
    pub adaptive_radius: Option<u32>,
    /// Write render statistics as JSON
    #[arg(long, value_name = "FILE.json")]
    pub stats: Option<PathBuf>,
    /// No progress bar or summary
    #[arg(short, long)]
    pub quiet: bool,
    /// What the image shows: shaded, normals, geometric_normals, depth, albedo, cost [default:
    /// the scene's]
    #[arg(long, value_name = "NAME", value_parser = view)]
    pub view: Option<View>,
    /// Also print the RMSE etc. against REF.png|REF.exr (and add it to --stats)
    #[arg(long, value_name = "REF", value_parser = image_path)]
    pub reference: Option<PathBuf>,
    /// The light transport: whitted or path (global illumination) [default: the scene's]
    #[arg(long, value_name = "NAME", value_parser = integrator)]
    pub integrator: Option<Integrator>,
}

/// A usage error of subcommand `sub` raised after parsing (a size the builder refuses, a
/// pixel outside the image), worded and followed by its usage as clap's own errors are.
pub(super) fn usage(sub: &str, msg: impl Into<String>) -> CliError {
    let mut cli = Cli::command();
    // Building names every subcommand `glint SUB` in its usage line.
    cli.build();
    let kind = clap::error::ErrorKind::ValueValidation;
    let e = match cli.find_subcommand_mut(sub) {
        Some(cmd) => cmd.error(kind, msg.into()),
        None => cli.error(kind, msg.into()),
    };
    CliError::Usage(e.render().to_string())
}

/// Parses the arguments after the program name.
pub fn parse_args(args: impl IntoIterator<Item = String>) -> Result<Command, CliError> {
    let cli = match Cli::try_parse_from(std::iter::once("glint".to_string()).chain(args)) {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            return match e.kind() {
                ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => Ok(Command::Help(e.render().to_string())),
                _ => Err(CliError::Usage(e.render().to_string())),
            };
        }
    };
    Ok(match cli.command {
        None => Command::Viewer { scene: cli.scene },
        Some(Sub::Render(a)) => Command::Render(a),
        Some(Sub::Compare(a)) => Command::Compare(a),
        Some(Sub::Inspect(a)) => Command::Inspect(a),
        Some(Sub::Completions { shell }) => {
            let mut script = Vec::new();
            clap_complete::generate(shell, &mut Cli::command(), "glint", &mut script);
            Command::Completions(String::from_utf8_lossy(&script).into_owned())
        }
    })
}

/// An image path with a known extension (.png or .exr, any case).
pub(super) fn image_path(s: &str) -> Result<PathBuf, String> {
    let p = PathBuf::from(s);
    match ImageFormat::from_path(&p) {
        Some(_) => Ok(p),
        None => Err("unknown extension; use .png or .exr".into()),
    }
}

fn thread_count(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (1..=1024).contains(&n) => Ok(n),
        _ => Err("expected a thread count in 1..=1024".into()),
    }
}

fn exposure(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v.abs() <= 40.0 => Ok(v),
        _ => Err("expected stops in [-40, 40]".into()),
    }
}

fn non_negative(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err("expected a finite number >= 0".into()),
    }
}

fn view(s: &str) -> Result<View, String> {
    View::from_name(s).ok_or_else(|| format!("one of {}", View::ALL.map(|v| v.name()).join(", ")))
}

/// The value of `--integrator`: `whitted` or `path`.
pub(super) fn integrator(s: &str) -> Result<Integrator, String> {
    match s {
        "whitted" => Ok(Integrator::Whitted),
        "path" => Ok(Integrator::Path),
        _ => Err("whitted or path".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Command, CliError> {
        parse_args(s.split_whitespace().map(String::from))
    }

    #[test]
    fn parses_render_flags() {
        let Ok(Command::Render(a)) =
            parse("render s.toml -o out.png --spp 4 --threads 2 --seed 9 --stats s.json --exposure -1.5")
        else {
            panic!("should parse");
        };
        assert_eq!((a.spp, a.threads, a.seed), (Some(4), Some(2), Some(9)));
        assert_eq!(a.stats, Some(PathBuf::from("s.json")));
        assert_eq!(a.exposure_ev, Some(-1.5));
    }

    #[test]
    fn bad_values_are_named() {
        let e = parse("render s.toml -o out.png --spp zero").expect_err("bad");
        assert!(e.to_string().contains("--spp") && e.to_string().contains("zero"));
        assert_eq!(e.exit_code(), 2);
        let e = parse("render s.toml -o out.jpg").expect_err("ext");
        assert!(e.to_string().contains("unknown extension"));
        assert!(parse("render s.toml").is_err());
        let e = parse("render s.toml -o o.png --integrator bidir").expect_err("integrator");
        assert!(e.to_string().contains("--integrator") && e.to_string().contains("bidir"));
        let Ok(Command::Render(a)) = parse("render s.toml -o o.png --integrator path") else {
            panic!("should parse");
        };
        assert_eq!(a.integrator, Some(Integrator::Path));
        let e = parse("render s.toml -o o.png --spp").expect_err("no value");
        assert!(e.to_string().contains("a value is required for '--spp <N>'"), "{e}");
        assert!(parse("--bogus").is_err());
        assert_eq!(parse("").expect("viewer"), Command::Viewer { scene: None });
        assert_eq!(
            parse("m.glb").expect("viewer"),
            Command::Viewer {
                scene: Some(PathBuf::from("m.glb"))
            }
        );
    }

    #[test]
    fn every_subcommand_has_help_and_completions_are_generated() {
        for sub in ["", "render ", "compare ", "inspect "] {
            let Ok(Command::Help(text)) = parse(&format!("{sub}--help")) else {
                panic!("{sub}--help");
            };
            assert!(text.contains("Usage: glint"), "{text}");
        }
        let Ok(Command::Help(version)) = parse("--version") else {
            panic!("--version");
        };
        assert!(version.contains(env!("CARGO_PKG_VERSION")));
        let Ok(Command::Completions(script)) = parse("completions bash") else {
            panic!("completions");
        };
        assert!(
            script.contains("glint") && script.contains("--integrator"),
            "{}",
            &script[..200]
        );
    }
}
