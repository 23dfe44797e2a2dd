//! `glint inspect SCENE.toml --pixel X,Y [--sample N] [--json OUT.json]`: the ray tree of
//! one camera sample of one pixel, printed as an indented tree (and written as JSON).

use super::CliError;
use super::args::{number, usage};
use crate::scene::{SceneBuilder, SceneSource};
use crate::tracer::Skips;
use crate::tracer::inspect::{InspectError, RayTree, SceneNames, inspect_pixel};
use std::path::PathBuf;

/// Options of `glint inspect`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InspectArgs {
    pub scene: PathBuf,
    /// The pixel, (0, 0) the top-left corner.
    pub x: u32,
    pub y: u32,
    /// Which of the pixel's camera samples (default 0, the first).
    pub sample: u32,
    pub json: Option<PathBuf>,
    /// Image size overrides (pixel coordinates refer to this size).
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub seed: Option<u64>,
    /// The scene's integrator overridden (a Whitted ray tree or a path).
    pub integrator: Option<crate::scene_desc::Integrator>,
    /// No tree on standard output.
    pub quiet: bool,
}

/// `X,Y` as two whole numbers.
fn parse_pixel(v: &str) -> Option<(u32, u32)> {
    let (x, y) = v.split_once(',')?;
    Some((x.trim().parse().ok()?, y.trim().parse().ok()?))
}

/// Parses the arguments after `inspect`.
pub fn parse_inspect(args: impl IntoIterator<Item = String>) -> Result<InspectArgs, CliError> {
    let mut it = args.into_iter();
    let mut a = InspectArgs::default();
    let (mut scene, mut pixel) = (None, None);
    while let Some(arg) = it.next() {
        match arg.as_str() {
            "--pixel" | "-p" => {
                let v = it.next().ok_or_else(|| usage("--pixel: missing X,Y"))?;
                pixel = Some(parse_pixel(&v).ok_or_else(|| {
                    usage(format!(
                        "--pixel: expected X,Y (two whole numbers >= 0, e.g. 120,80), got '{v}'"
                    ))
                })?);
            }
            "--sample" => a.sample = number(&arg, it.next(), "a sample index >= 0", |_: &u32| true)?,
            "--json" => a.json = Some(PathBuf::from(it.next().ok_or_else(|| usage("--json: missing file"))?)),
            "--width" => a.width = Some(number(&arg, it.next(), "a width in pixels >= 1", |&n: &u32| n >= 1)?),
            "--height" => a.height = Some(number(&arg, it.next(), "a height in pixels >= 1", |&n: &u32| n >= 1)?),
            "--seed" => a.seed = Some(number(&arg, it.next(), "a whole number", |_: &u64| true)?),
            "--integrator" => a.integrator = Some(super::args::integrator_option(it.next())?),
            "--quiet" | "-q" => a.quiet = true,
            f if f.starts_with('-') => return Err(usage(format!("inspect: unknown option '{f}'"))),
            _ if scene.is_none() => scene = Some(PathBuf::from(arg)),
            _ => return Err(usage(format!("inspect: unexpected argument '{arg}'"))),
        }
    }
    a.scene = scene.ok_or_else(|| usage("inspect: missing SCENE.toml"))?;
    (a.x, a.y) = pixel.ok_or_else(|| usage("inspect: missing --pixel X,Y"))?;
    Ok(a)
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
    let tree = inspect_pixel(&scene, &names, a.x, a.y, a.sample, Skips::default()).map_err(|e| match e {
        InspectError::PixelOutside { .. } => usage(format!("--pixel {},{}: {e}", a.x, a.y)),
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
        parse_inspect(s.split_whitespace().map(String::from))
    }

    #[test]
    fn parses_pixel_sample_and_json() {
        let a = parse("s.toml --pixel 12,7 --sample 3 --json t.json").expect("parses");
        assert_eq!((a.x, a.y, a.sample), (12, 7, 3));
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
                .contains("missing --pixel")
        );
        assert!(
            parse("--pixel 1,2")
                .expect_err("no scene")
                .to_string()
                .contains("missing SCENE.toml")
        );
        assert!(parse("s.toml --pixel 1,2 --bogus").is_err());
    }
}
