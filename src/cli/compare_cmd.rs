//! `glint compare A B [--diff OUT.png] [--json OUT.json]`: the error of image A against the
//! reference B, and the `--reference` part of `glint render`. The metrics themselves live in
//! [`crate::compare`]; this file parses, loads, prints and writes.

use super::CliError;
use crate::compare::{Image, Metrics, compare_to_reference, heat_map_to_reference};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Options of `glint compare`.
#[derive(clap::Args, Clone, Debug, Default, PartialEq)]
pub struct CompareArgs {
    /// The image under test (.png or .exr)
    #[arg(value_name = "A", value_parser = super::args::image_path)]
    pub image: PathBuf,
    /// The reference it is measured against (relMSE divides by its values)
    #[arg(value_name = "B", value_parser = super::args::image_path)]
    pub reference: PathBuf,
    /// Write the difference heat map (PNG)
    #[arg(long, value_name = "OUT.png", value_parser = png_path)]
    pub diff: Option<PathBuf>,
    /// Write the metrics as JSON
    #[arg(long, value_name = "OUT.json")]
    pub json: Option<PathBuf>,
}

fn png_path(s: &str) -> Result<PathBuf, String> {
    let p = PathBuf::from(s);
    match crate::image_io::ImageFormat::from_path(&p) {
        Some(crate::image_io::ImageFormat::Png) => Ok(p),
        _ => Err("the heat map is written as .png".into()),
    }
}

/// The `--json` document of `glint compare`, and the `reference` object of `glint render
/// --stats`.
#[derive(Clone, Debug, Serialize)]
pub struct CompareJson {
    pub image: String,
    pub reference: String,
    #[serde(flatten)]
    pub metrics: Metrics,
    /// The image was clamped to [0, 1] because the reference is 8-bit (PNG).
    pub clamped_to_8bit_range: bool,
    /// The heat map written, and the difference luminance at its full scale.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diff: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diff_scale: Option<f32>,
}

fn load(path: &Path) -> Result<Image, CliError> {
    Image::load(path).map_err(|e| CliError::Output(format!("cannot read image {e}")))
}

/// Runs `glint compare`: prints the metrics to stdout, writes the heat map and JSON.
pub fn run_compare(a: &CompareArgs) -> Result<CompareJson, CliError> {
    let image = load(&a.image)?;
    let reference = load(&a.reference)?;
    let mismatch = |e: crate::compare::CompareError| {
        CliError::Output(format!("{} vs {}: {e}", a.image.display(), a.reference.display()))
    };
    let metrics = compare_to_reference(&image, &reference).map_err(mismatch)?;
    let mut out = CompareJson {
        image: a.image.display().to_string(),
        reference: a.reference.display().to_string(),
        metrics,
        clamped_to_8bit_range: reference.eight_bit && !image.eight_bit,
        diff: None,
        diff_scale: None,
    };
    if let Some(path) = &a.diff {
        let map = heat_map_to_reference(&image, &reference, None).map_err(mismatch)?;
        map.save_png(path).map_err(|e| CliError::Output(e.to_string()))?;
        out.diff = Some(path.display().to_string());
        out.diff_scale = Some(map.scale);
    }
    println!("{}", summary(&out));
    if let Some(path) = &a.json {
        write_json(path, &out)?;
    }
    Ok(out)
}

/// One line: `RMSE 0.0123  relMSE 0.0456  PSNR 38.2 dB  max 0.25`.
pub fn summary(c: &CompareJson) -> String {
    let m = &c.metrics;
    let psnr = match m.psnr_db {
        Some(p) => format!("{p:.2} dB"),
        None => "inf (identical)".into(),
    };
    let mut s = format!(
        "{} vs {} ({}x{}): RMSE {:.6}  relMSE {:.6}  PSNR {psnr}  max {:.6}",
        c.image, c.reference, m.width, m.height, m.rmse, m.rel_mse, m.max_abs_diff
    );
    if c.clamped_to_8bit_range {
        s.push_str("  (image clamped to [0, 1]: the reference is 8-bit)");
    }
    if let (Some(d), Some(k)) = (&c.diff, c.diff_scale) {
        s.push_str(&format!(
            "\ndifference heat map: {d} (full scale = luminance difference {k:.6}; larger ones saturate)"
        ));
    }
    s
}

fn write_json(path: &Path, v: &impl Serialize) -> Result<(), CliError> {
    let json = serde_json::to_string_pretty(v).map_err(|e| CliError::Output(e.to_string()))?;
    crate::atomic_file::write_atomically(path, json.as_bytes())
        .map_err(|e| CliError::Output(format!("{}: cannot write: {e}", path.display())))
}

/// Loads `glint render --reference` before tracing, so a missing file or a size that does not
/// match the render (`width x height`) fails at once.
pub fn load_reference(path: &Path, width: u32, height: u32) -> Result<Image, CliError> {
    let r = load(path)?;
    if (r.width, r.height) != (width, height) {
        return Err(CliError::Output(format!(
            "--reference {}: the reference is {}x{}, the render {width}x{height}",
            path.display(),
            r.width,
            r.height
        )));
    }
    Ok(r)
}

/// The metrics of a render (linear, exposure applied as written) against its reference,
/// printed unless `quiet`.
pub fn reference_metrics(
    path: &Path,
    reference: &Image,
    rendered: Vec<glam::Vec3>,
    width: u32,
    height: u32,
    quiet: bool,
) -> Result<CompareJson, CliError> {
    let image = Image {
        width,
        height,
        pixels: rendered,
        eight_bit: false,
    };
    let metrics = compare_to_reference(&image, reference)
        .map_err(|e| CliError::Output(format!("--reference {}: {e}", path.display())))?;
    let out = CompareJson {
        image: "render".into(),
        reference: path.display().to_string(),
        metrics,
        clamped_to_8bit_range: reference.eight_bit,
        diff: None,
        diff_scale: None,
    };
    if !quiet {
        eprintln!("{}", summary(&out));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{Command, parse_args};

    fn parse(s: &str) -> Result<CompareArgs, CliError> {
        match parse_args(format!("compare {s}").split_whitespace().map(String::from))? {
            Command::Compare(a) => Ok(a),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn parses_files_and_flags() {
        let a = parse("a.png b.exr --diff d.png --json m.json").expect("ok");
        assert_eq!(a.image, PathBuf::from("a.png"));
        assert_eq!(a.reference, PathBuf::from("b.exr"));
        assert_eq!(a.diff, Some(PathBuf::from("d.png")));
        assert_eq!(a.json, Some(PathBuf::from("m.json")));
    }

    #[test]
    fn bad_arguments_are_usage_errors() {
        for bad in [
            "a.png",
            "a.png b.png c.png",
            "a.jpg b.png",
            "a.png b.png --diff d.exr",
            "a.png b.png --x",
        ] {
            let e = parse(bad).expect_err(bad);
            assert_eq!(e.exit_code(), 2, "{bad}: {e}");
        }
    }
}
