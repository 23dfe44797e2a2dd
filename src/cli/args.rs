//! Argument parsing for `glint`.

use super::CliError;
use std::path::PathBuf;

pub const USAGE: &str = "usage:
  glint [SCENE.toml]                      open the viewer (default: scenes/default.toml)
  glint render SCENE.toml -o OUT.png|OUT.exr [options]
                                          SCENE may also be a glTF model (.gltf, .glb): it opens
                                          framed, under a sky and a key light, on a ground
  glint compare A.png|A.exr B.png|B.exr [--diff OUT.png] [--json OUT.json]
                                          RMSE, relMSE, PSNR and max difference of A against
                                          the reference B (exit 1 if unreadable or sizes differ)
  glint inspect SCENE.toml --pixel X,Y [--sample N] [--json OUT.json]
                                          the ray tree of one pixel's sample: every ray, what it
                                          hit, normals, shading terms, each branch's contribution
                                          (also --width W --height H --seed S --integrator NAME
                                          --quiet; a path-traced sample is a chain of bounces)
options for render:
  -o, --output FILE     output image; .png (sRGB 8-bit) or .exr (linear float)
  --width W --height H  image size in pixels (default: the scene's [render])
  --spp N               samples per pixel
  --threads T           render threads (default: all cores; the image is the same)
  --seed S              sample sequence seed
  --exposure EV         display exposure in stops (PNG and EXR)
  --adaptive T          adaptive sampling threshold (relative error; 0 = off)
  --adaptive-min-spp N  samples before adaptive sampling may stop a pixel (>= 1)
  --adaptive-radius R   a pixel stops only with its neighbours within R pixels (0-8)
  --view NAME           shaded (default), normals, geometric_normals, depth, albedo, cost
  --integrator NAME     whitted or path (global illumination); default: the scene's
  --stats FILE.json     write render statistics as JSON
  --reference REF       also print the RMSE etc. against REF.png|REF.exr (and add it to --stats)
  --quiet               no progress bar or summary";

/// What to do.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    Viewer { scene: Option<PathBuf> },
    Render(RenderArgs),
    Compare(super::CompareArgs),
    Inspect(super::InspectArgs),
    Help,
}

/// Options of `glint render`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderArgs {
    pub scene: PathBuf,
    pub output: PathBuf,
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub spp: Option<u32>,
    pub threads: Option<usize>,
    pub seed: Option<u64>,
    pub exposure_ev: Option<f32>,
    pub adaptive_threshold: Option<f32>,
    pub adaptive_min_spp: Option<u32>,
    pub adaptive_radius: Option<u32>,
    pub stats: Option<PathBuf>,
    pub quiet: bool,
    /// What the image shows (`--view`); the scene's `[render] view` when absent.
    pub view: Option<crate::tracer::views::View>,
    /// A PNG or EXR to measure the render against (`--reference`).
    pub reference: Option<PathBuf>,
    /// The light transport (`--integrator`); the scene's `[render] integrator` when absent.
    pub integrator: Option<crate::scene_desc::Integrator>,
}

pub(super) fn usage(msg: impl Into<String>) -> CliError {
    CliError::Usage(msg.into())
}

/// A flag's value parsed as `T` and checked by `ok`; the error names the flag and says
/// what was expected.
pub(super) fn number<T: std::str::FromStr>(
    flag: &str,
    v: Option<String>,
    what: &str,
    ok: impl Fn(&T) -> bool,
) -> Result<T, CliError> {
    let v = v.ok_or_else(|| usage(format!("{flag}: missing value (expected {what})")))?;
    match v.parse::<T>() {
        Ok(n) if ok(&n) => Ok(n),
        _ => Err(usage(format!("{flag}: expected {what}, got '{v}'"))),
    }
}

/// Parses the arguments after the program name.
pub fn parse_args(args: impl IntoIterator<Item = String>) -> Result<Command, CliError> {
    let mut it = args.into_iter();
    let Some(first) = it.next() else {
        return Ok(Command::Viewer { scene: None });
    };
    match first.as_str() {
        "-h" | "--help" | "help" => return Ok(Command::Help),
        "render" => {}
        "compare" => return super::compare_cmd::parse_compare(it).map(Command::Compare),
        "inspect" => return super::inspect_cmd::parse_inspect(it).map(Command::Inspect),
        f if f.starts_with('-') => return Err(usage(format!("unknown option '{f}'"))),
        _ => {
            if let Some(extra) = it.next() {
                return Err(usage(format!("unexpected argument '{extra}'")));
            }
            return Ok(Command::Viewer {
                scene: Some(PathBuf::from(first)),
            });
        }
    }
    let mut a = RenderArgs::default();
    let mut scene = None;
    let mut output = None;
    while let Some(arg) = it.next() {
        match arg.as_str() {
            "-o" | "--output" => {
                output = Some(PathBuf::from(
                    it.next().ok_or_else(|| usage("-o: missing output file"))?,
                ))
            }
            "--width" => a.width = Some(number(&arg, it.next(), "a width in pixels >= 1", |&n: &u32| n >= 1)?),
            "--height" => a.height = Some(number(&arg, it.next(), "a height in pixels >= 1", |&n: &u32| n >= 1)?),
            "--spp" => a.spp = Some(number(&arg, it.next(), "a whole number >= 1", |&n: &u32| n >= 1)?),
            "--threads" => {
                a.threads = Some(number(&arg, it.next(), "a thread count >= 1", |&n: &usize| {
                    (1..=1024).contains(&n)
                })?)
            }
            "--seed" => a.seed = Some(number(&arg, it.next(), "a whole number", |_: &u64| true)?),
            "--exposure" => {
                a.exposure_ev = Some(number(&arg, it.next(), "stops in [-40, 40]", |v: &f32| {
                    v.is_finite() && v.abs() <= 40.0
                })?)
            }
            "--adaptive" => {
                a.adaptive_threshold = Some(number(&arg, it.next(), "a threshold >= 0", |v: &f32| {
                    v.is_finite() && *v >= 0.0
                })?)
            }
            "--adaptive-min-spp" => {
                a.adaptive_min_spp = Some(number(&arg, it.next(), "a whole number >= 1", |v: &u32| *v >= 1)?)
            }
            "--adaptive-radius" => {
                a.adaptive_radius = Some(number(&arg, it.next(), "pixels in 0..=8", |v: &u32| *v <= 8)?)
            }
            "--stats" => a.stats = Some(PathBuf::from(it.next().ok_or_else(|| usage("--stats: missing file"))?)),
            "--quiet" | "-q" => a.quiet = true,
            "--reference" => {
                a.reference = Some(PathBuf::from(
                    it.next().ok_or_else(|| usage("--reference: missing file"))?,
                ))
            }
            "--view" => {
                let name = it.next().ok_or_else(|| usage("--view: missing view name"))?;
                let names = crate::tracer::views::View::ALL.map(|v| v.name()).join(", ");
                a.view = Some(
                    crate::tracer::views::View::from_name(&name)
                        .ok_or_else(|| usage(format!("--view: unknown view '{name}' (one of {names})")))?,
                );
            }
            "--integrator" => a.integrator = Some(integrator_option(it.next())?),
            "-h" | "--help" => return Ok(Command::Help),
            f if f.starts_with('-') => return Err(usage(format!("unknown option '{f}'"))),
            _ if scene.is_none() => scene = Some(PathBuf::from(arg)),
            _ => return Err(usage(format!("unexpected argument '{arg}'"))),
        }
    }
    a.scene = scene.ok_or_else(|| usage("render: missing SCENE.toml"))?;
    a.output = output.ok_or_else(|| usage("render: missing -o OUT.png|OUT.exr"))?;
    if crate::image_io::ImageFormat::from_path(&a.output).is_none() {
        return Err(usage(format!(
            "-o {}: unknown extension; use .png or .exr",
            a.output.display()
        )));
    }
    Ok(Command::Render(a))
}

/// The value of `--integrator`: `whitted` or `path`.
pub fn integrator_option(value: Option<String>) -> Result<crate::scene_desc::Integrator, CliError> {
    use crate::scene_desc::Integrator;
    let name = value.ok_or_else(|| usage("--integrator: missing name (whitted or path)"))?;
    match name.as_str() {
        "whitted" => Ok(Integrator::Whitted),
        "path" => Ok(Integrator::Path),
        _ => Err(usage(format!(
            "--integrator: unknown integrator '{name}' (whitted or path)"
        ))),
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
        let Ok(Command::Render(a)) = parse("render s.toml -o out.png --spp 4 --threads 2 --seed 9 --stats s.json")
        else {
            panic!("should parse");
        };
        assert_eq!((a.spp, a.threads, a.seed), (Some(4), Some(2), Some(9)));
        assert_eq!(a.stats, Some(PathBuf::from("s.json")));
    }

    #[test]
    fn bad_values_are_named() {
        let e = parse("render s.toml -o out.png --spp zero").expect_err("bad");
        assert!(e.to_string().contains("--spp") && e.to_string().contains("zero"));
        let e = parse("render s.toml -o out.jpg").expect_err("ext");
        assert!(e.to_string().contains("unknown extension"));
        assert!(parse("render s.toml").is_err());
        let e = parse("render s.toml -o o.png --integrator bidir").expect_err("integrator");
        assert!(e.to_string().contains("--integrator") && e.to_string().contains("bidir"));
        let Ok(Command::Render(a)) = parse("render s.toml -o o.png --integrator path") else {
            panic!("should parse");
        };
        assert_eq!(a.integrator, Some(crate::scene_desc::Integrator::Path));
        assert!(parse("--bogus").is_err());
        assert_eq!(parse("").expect("viewer"), Command::Viewer { scene: None });
    }
}
