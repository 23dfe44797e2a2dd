//! `glint inspect SCENE.toml --pixel X,Y [--sample N] [--json OUT.json]`: the ray tree of
//! one camera sample of one pixel, printed as an indented tree (and written as JSON).

use super::CliError;
use super::args::usage;
use crate::scene::{SceneBuilder, SceneSource};
use crate::tracer::Skips;
use crate::tracer::inspect::{InspectError, RayTree, SceneNames, inspect_pixel};
use std::path::PathBuf;

/// Options of `glint inspect`.
#[derive(clap::Args, Clone, Debug, Default, PartialEq)]
pub struct InspectArgs {
    /// Scene file (.toml) or model (.obj, .gltf, .glb)
    #[arg(value_name = "SCENE")]
    pub scene: PathBuf,
    /// The pixel, X,Y with (0, 0) the top-left corner
    #[arg(short, long, value_name = "X,Y", allow_hyphen_values = true, value_parser = parse_pixel)]
    pub pixel: (u32, u32),
    /// Which of the pixel's camera samples
    #[arg(long, allow_negative_numbers = true, value_name = "N", default_value_t = 0)]
    pub sample: u32,
    /// Write the tree as JSON
    #[arg(long, value_name = "OUT.json")]
    pub json: Option<PathBuf>,
    /// Image width override (the pixel refers to this size)
    #[arg(long, allow_negative_numbers = true, value_name = "W", value_parser = clap::value_parser!(u32).range(1..))]
    pub width: Option<u32>,
    /// Image height override
    #[arg(long, allow_negative_numbers = true, value_name = "H", value_parser = clap::value_parser!(u32).range(1..))]
    pub height: Option<u32>,
    /// Sample sequence seed
    #[arg(long, allow_negative_numbers = true, value_name = "S")]
    pub seed: Option<u64>,
    /// The scene's integrator overridden: whitted (a ray tree) or path (a chain of bounces)
    #[arg(long, value_name = "NAME", value_parser = super::args::integrator)]
    pub integrator: Option<crate::scene_desc::Integrator>,
    /// No tree on standard output
    #[arg(short, long)]
    pub quiet: bool,
}

/// `X,Y` as two whole numbers.
fn parse_pixel(v: &str) -> Result<(u32, u32), String> {
    let bad = || "expected X,Y (two whole numbers >= 0, e.g. 120,80)".to_string();
    let (x, y) = v.split_once(',').ok_or_else(bad)?;
    Ok((
        x.trim().parse().map_err(|_| bad())?,
        y.trim().parse().map_err(|_| bad())?,
    ))
}

/// Runs `glint inspect`: prints the tree (unless `quiet`) and writes `--json`.
pub fn run_inspect(a: &InspectArgs) -> Result<RayTree, CliError> {
    let (mut desc, source) = SceneSource::read(&a.scene)?;
    if let Some(w) = a.width {
        desc.render.width = w;
    }
    if let Some(h) = a.height {
        desc.render.height = h;
    }
    if let Some(s) = a.seed {
        desc.render.seed = s;
    }
    if let Some(i) = a.integrator {
        desc.render.integrator = i;
    }
    let scene = SceneBuilder::default().build(&desc, &source)?;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    let names = SceneNames::from_desc(&desc);
    let tree =
        inspect_pixel(&scene, &names, a.pixel.0, a.pixel.1, a.sample, Skips::default()).map_err(|e| match e {
            InspectError::PixelOutside { .. } => usage("inspect", format!("--pixel {},{}: {e}", a.pixel.0, a.pixel.1)),
        })?;
    if !a.quiet {
        print!("{}", tree.to_text());
    }
    if let Some(path) = &a.json {
        crate::atomic_file::write_atomically(path, tree.to_json().as_bytes())
            .map_err(|e| CliError::Output(format!("{}: {e}", path.display())))?;
    }
    Ok(tree)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<InspectArgs, CliError> {
        match crate::cli::parse_args(format!("inspect {s}").split_whitespace().map(String::from))? {
            crate::cli::Command::Inspect(a) => Ok(a),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn parses_pixel_sample_and_json() {
        let a = parse("s.toml --pixel 12,7 --sample 3 --json t.json").expect("parses");
        assert_eq!((a.pixel, a.sample), ((12, 7), 3));
        assert_eq!(a.json, Some(PathBuf::from("t.json")));
        assert_eq!(a.scene, PathBuf::from("s.toml"));
    }

    #[test]
    fn bad_pixels_are_named() {
        for bad in [
            "s.toml --pixel 12",
            "s.toml --pixel -1,2",
            "s.toml --pixel a,b",
            "s.toml --pixel 1,2,3",
        ] {
            let e = parse(bad).expect_err(bad).to_string();
            assert!(e.contains("--pixel") && e.contains("X,Y"), "{bad}: {e}");
        }
        assert!(
            parse("s.toml")
                .expect_err("no pixel")
                .to_string()
                .contains("--pixel <X,Y>")
        );
        assert!(
            parse("--pixel 1,2")
                .expect_err("no scene")
                .to_string()
                .contains("<SCENE>")
        );
        assert!(parse("s.toml --pixel 1,2 --bogus").is_err());
    }
}
