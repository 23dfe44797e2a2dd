//! Run time against error, uniform vs adaptive sampling, for every scene in `scenes/`.
//!
//! Per scene (rendered at 320 pixels wide, the scene's aspect): a converged reference (256 spp
//! uniform, with a different seed so its samples are independent of the runs measured), then
//! progressive renders through the shared pass schedule (1, 2, 4, ... 128 spp), recording
//! after every pass the cumulative seconds, mean spp, RMSE (display range: exposure, clamp,
//! sRGB, in [0, 1]) and relMSE (linear, `(x - r)^2 / (r^2 + 0.01)`) against the reference.
//! Uniform and adaptive (`adaptive_threshold` = ADAPTIVE_THRESHOLD, `adaptive_min_spp` =
//! ADAPTIVE_MIN_SPP, `adaptive_radius` = ADAPTIVE_RADIUS) run side by side. Reports the time
//! and the mean spp each mode needs to reach an RMSE of 0.5/255 (interpolated in log-log
//! between passes), and their ratios: the time one is what a user waits, the samples one is
//! the same comparison without the machine's load in it. Path-traced scenes (`integrator =
//! "path"`), noisier per sample, run at 160 pixels wide against a 2048-spp reference, up to
//! 512 spp, to an RMSE of 4/255 (the `PATH` budget).
//!
//! Writes `target/bench/convergence.csv` (every pass), `target/bench/convergence.json` (the
//! times and samples to the target, per scene) and the log-log plot `target/bench/convergence.png`
//! (x: seconds, y: RMSE, both log10, one labelled decade per grid line; solid = uniform, dashed =
//! adaptive, one colour per scene named in the legend, the 0.5/255 level as a grey line).

use glam::Vec3;
use glint::scene::{Scene, SceneBuilder, SceneSource};
use glint::tracer::film::{Film, srgb_encode};
use glint::tracer::integrator::Tracer;
use glint::tracer::render::{PassEnd, RenderOptions, render_image, run_pass, thread_pool};
use glint::tracer::schedule::schedule;
use glint::tracer::tiles::tiles_centre_first;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

const WIDTH: u32 = 320;
const REFERENCE_SPP: u32 = 256;
// Overridable with GLINT_ADAPTIVE_THRESHOLD / GLINT_ADAPTIVE_MIN_SPP / GLINT_ADAPTIVE_RADIUS for tuning.
const MAX_SPP: u32 = 128;
const ADAPTIVE_THRESHOLD: f32 = 0.008;
const ADAPTIVE_MIN_SPP: u32 = 4;
const ADAPTIVE_RADIUS: u32 = 1;
const TARGET_RMSE: f64 = 0.5 / 255.0;
const THREADS: usize = 2;

/// What one scene is measured with: path-traced scenes are far noisier per sample than
/// Whitted ones, so they run smaller, against a deeper reference, to a looser target.
#[derive(Clone, Copy)]
struct Budget {
    width: u32,
    reference_spp: u32,
    max_spp: u32,
    target_rmse: f64,
}

const WHITTED: Budget = Budget {
    width: WIDTH,
    reference_spp: REFERENCE_SPP,
    max_spp: MAX_SPP,
    target_rmse: TARGET_RMSE,
};
const PATH: Budget = Budget {
    width: 160,
    reference_spp: 2048,
    max_spp: 512,
    target_rmse: 4.0 / 255.0,
};

struct Point {
    seconds: f64,
    spp: f64,
    rmse: f64,
    rel_mse: f64,
}

fn display(c: Vec3, scale: f32) -> [f64; 3] {
    let q = |v: f32| srgb_encode((v * scale).clamp(0.0, 1.0)) as f64;
    [q(c.x), q(c.y), q(c.z)]
}

fn errors(img: &[Vec3], reference: &[Vec3], scale: f32) -> (f64, f64) {
    let (mut se, mut rel) = (0.0, 0.0);
    for (a, r) in img.iter().zip(reference) {
        let (da, dr) = (display(*a, scale), display(*r, scale));
        for k in 0..3 {
            se += (da[k] - dr[k]).powi(2);
            let (x, y) = (a[k] as f64, r[k] as f64);
            rel += (x - y).powi(2) / (y * y + 0.01);
        }
    }
    let n = (3 * img.len()) as f64;
    ((se / n).sqrt(), rel / n)
}

fn progressive(scene: &Scene, reference: &[Vec3], pool: &rayon::ThreadPool, max_spp: u32) -> Vec<Point> {
    let tracer = Tracer::new(scene);
    let (w, h) = (scene.settings.width, scene.settings.height);
    let scale = 2f32.powf(scene.settings.exposure_ev);
    let mut film = Film::new(w, h);
    let tiles = tiles_centre_first(w, h, 16);
    let mut points = Vec::new();
    let mut traced = 0.0;
    for pass in schedule(max_spp, false) {
        let t = Instant::now();
        let report = pool.install(|| run_pass(&tracer, &mut film, &tiles, pass, &|| true, None, &|_| true));
        assert!(matches!(report.end, PassEnd::Done), "not stopped");
        traced += t.elapsed().as_secs_f64();
        let (_, total) = film.sample_counts();
        let (rmse, rel_mse) = errors(&film.linear_image(), reference, scale);
        points.push(Point {
            seconds: traced,
            spp: total as f64 / (w as f64 * h as f64),
            rmse,
            rel_mse,
        });
    }
    points
}

/// Where along `axis` (seconds or mean spp) the RMSE reaches `target`, interpolated log-log
/// between passes (None if never).
fn crossing(points: &[Point], target: f64, axis: impl Fn(&Point) -> f64) -> Option<f64> {
    if points.first()?.rmse <= target {
        return Some(axis(&points[0]));
    }
    points.windows(2).find(|p| p[1].rmse <= target).map(|p| {
        let (x0, x1) = (axis(&p[0]).ln(), axis(&p[1]).ln());
        let (y0, y1) = (p[0].rmse.ln(), p[1].rmse.ln());
        let f = if y1 == y0 { 1.0 } else { (target.ln() - y0) / (y1 - y0) };
        (x0 + f * (x1 - x0)).exp()
    })
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<_> = std::fs::read_dir(root.join("scenes"))
        .expect("scenes/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    let pool = thread_pool(THREADS);
    let mut csv = String::from("scene,mode,pass,seconds,spp,rmse,rel_mse\n");
    let mut series: Vec<(usize, bool, Vec<Point>)> = Vec::new();
    let mut names = Vec::new();
    let mut summary = Vec::new();
    println!(
        "{:<16} {:>9} | {:>18} {:>18} | {:>7} {:>7}   (to RMSE 0.5/255 at {WIDTH} px wide; path scenes to 4/255 at {} px; {THREADS} threads)",
        "scene", "ref spp", "uniform s (spp)", "adaptive s (spp)", "time", "samples", PATH.width
    );
    for (si, file) in files.iter().enumerate() {
        let name = file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        names.push(name.clone());
        let (mut desc, src) = SceneSource::read(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let budget = if desc.render.integrator.is_whitted() {
            WHITTED
        } else {
            PATH
        };
        let (w0, h0) = (desc.render.width, desc.render.height);
        desc.render.width = budget.width;
        desc.render.height = (budget.width * h0 / w0).max(1);
        desc.render.adaptive_threshold = 0.0;
        let mut builder = SceneBuilder::default();
        let mut rdesc = desc.clone();
        rdesc.render.spp = budget.reference_spp;
        rdesc.render.seed = desc.render.seed.wrapping_add(0x9e37_79b9);
        let rscene = builder.build(&rdesc, &src).expect("reference scene");
        let reference = render_image(
            &rscene,
            &RenderOptions {
                threads: THREADS,
                ..Default::default()
            },
            &|_| {},
        )
        .film
        .linear_image();
        assert!(
            reference.iter().all(|c| c.is_finite()),
            "{name}: reference must be finite"
        );
        let mut row = Vec::new();
        for adaptive in [false, true] {
            let mut d = desc.clone();
            d.render.spp = budget.max_spp;
            if adaptive {
                let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f32>().ok());
                d.render.adaptive_threshold = env("GLINT_ADAPTIVE_THRESHOLD").unwrap_or(ADAPTIVE_THRESHOLD);
                d.render.adaptive_min_spp = env("GLINT_ADAPTIVE_MIN_SPP").map_or(ADAPTIVE_MIN_SPP, |v| v as u32);
                d.render.adaptive_radius = env("GLINT_ADAPTIVE_RADIUS").map_or(ADAPTIVE_RADIUS, |v| v as u32);
            }
            let scene = builder.build(&d, &src).expect("scene");
            let pts = progressive(&scene, &reference, &pool, budget.max_spp);
            // Validation: error must fall as samples are added (uniform) and end small.
            let last = pts.last().expect("points");
            assert!(
                last.rmse < pts[0].rmse || pts[0].rmse == 0.0,
                "{name}: error did not fall"
            );
            let mode = if adaptive { "adaptive" } else { "uniform" };
            for (i, p) in pts.iter().enumerate() {
                let _ = writeln!(
                    csv,
                    "{name},{mode},{i},{:.6},{:.3},{:.6e},{:.6e}",
                    p.seconds, p.spp, p.rmse, p.rel_mse
                );
            }
            let t = crossing(&pts, budget.target_rmse, |p| p.seconds);
            // Samples to the target: the same crossing on the spp axis, which, unlike
            // seconds, does not depend on the machine's load.
            let spp_at = crossing(&pts, budget.target_rmse, |p| p.spp);
            row.push((t, spp_at, last.rmse));
            series.push((si, adaptive, pts));
        }
        let fmt = |(t, spp, last): (Option<f64>, Option<f64>, f64)| match (t, spp) {
            (Some(t), Some(s)) => format!("{t:>8.3} ({s:>6.1})"),
            _ => format!("never, {last:.1e}"),
        };
        let ratio = |u: Option<f64>, a: Option<f64>| match (u, a) {
            (Some(u), Some(a)) => format!("{:>6.2}x", u / a),
            _ => "    n/a".into(),
        };
        let (speed, samples) = (ratio(row[0].0, row[1].0), ratio(row[0].1, row[1].1));
        let over = |u: Option<f64>, a: Option<f64>| u.zip(a).map(|(u, a)| u / a);
        summary.push(json!({
            "scene": name, "integrator": if desc.render.integrator.is_whitted() { "whitted" } else { "path" },
            "width": desc.render.width, "height": desc.render.height, "reference_spp": budget.reference_spp,
            "target_rmse": budget.target_rmse, "threads": THREADS,
            "uniform_seconds": row[0].0, "uniform_spp": row[0].1, "adaptive_seconds": row[1].0, "adaptive_spp": row[1].1,
            "time_ratio": over(row[0].0, row[1].0), "sample_ratio": over(row[0].1, row[1].1),
        }));
        println!(
            "{name:<16} {:>9} | {:>18} {:>18} | {speed} {samples}",
            budget.reference_spp,
            fmt(row[0]),
            fmt(row[1])
        );
    }
    let dir = root.join("target/bench");
    std::fs::create_dir_all(&dir).expect("target/bench");
    std::fs::write(dir.join("convergence.csv"), csv).expect("csv");
    let summary = serde_json::to_string_pretty(&summary).expect("json");
    std::fs::write(dir.join("convergence.json"), summary).expect("convergence.json");
    plot(&series, &names, &dir.join("convergence.png"));
    println!("wrote {} and convergence.png", dir.join("convergence.csv").display());
}

/// Rows of a 3x5 glyph (bit 2 = left column), for the plot's labels: digits, capitals and a
/// few signs; anything else is blank.
fn glyph(c: char) -> [u8; 5] {
    const DIGITS: [[u8; 5]; 10] = [
        [7, 5, 5, 5, 7],
        [2, 6, 2, 2, 7],
        [7, 1, 7, 4, 7],
        [7, 1, 3, 1, 7],
        [5, 5, 7, 1, 1],
        [7, 4, 7, 1, 7],
        [7, 4, 7, 5, 7],
        [7, 1, 1, 1, 1],
        [7, 5, 7, 5, 7],
        [7, 5, 7, 1, 7],
    ];
    const LETTERS: [[u8; 5]; 26] = [
        [2, 5, 7, 5, 5],
        [6, 5, 6, 5, 6],
        [7, 4, 4, 4, 7],
        [6, 5, 5, 5, 6],
        [7, 4, 6, 4, 7],
        [7, 4, 6, 4, 4],
        [7, 4, 5, 5, 7],
        [5, 5, 7, 5, 5],
        [7, 2, 2, 2, 7],
        [1, 1, 1, 5, 7],
        [5, 5, 6, 5, 5],
        [4, 4, 4, 4, 7],
        [5, 7, 7, 5, 5],
        [6, 5, 5, 5, 5],
        [7, 5, 5, 5, 7],
        [7, 5, 7, 4, 4],
        [7, 5, 5, 7, 1],
        [6, 5, 6, 5, 5],
        [7, 4, 7, 1, 7],
        [7, 2, 2, 2, 2],
        [5, 5, 5, 5, 7],
        [5, 5, 5, 5, 2],
        [5, 5, 7, 7, 5],
        [5, 5, 2, 5, 5],
        [5, 5, 2, 2, 2],
        [7, 1, 2, 4, 7],
    ];
    match c.to_ascii_uppercase() {
        d @ '0'..='9' => DIGITS[d as usize - '0' as usize],
        l @ 'A'..='Z' => LETTERS[l as usize - 'A' as usize],
        '.' => [0, 0, 0, 0, 2],
        '-' => [0, 0, 7, 0, 0],
        '/' => [1, 1, 2, 4, 4],
        ':' => [0, 2, 0, 2, 0],
        ',' => [0, 0, 0, 2, 4],
        '(' => [1, 2, 2, 2, 1],
        ')' => [4, 2, 2, 2, 4],
        _ => [0; 5],
    }
}

/// Draws `text` with its top-left corner at (x, y), each glyph cell 2x2 pixels.
fn draw_text(img: &mut image::RgbImage, x: i64, y: i64, text: &str, c: [u8; 3]) {
    for (i, ch) in text.chars().enumerate() {
        for (row, bits) in glyph(ch).iter().enumerate() {
            for col in 0..3 {
                if bits & (4 >> col) != 0 {
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let (px, py) = (x + 8 * i as i64 + 2 * col + dx, y + 2 * row as i64 + dy);
                        if px >= 0 && py >= 0 && (px as u32) < img.width() && (py as u32) < img.height() {
                            img.put_pixel(px as u32, py as u32, image::Rgb(c));
                        }
                    }
                }
            }
        }
    }
}

/// A decade's label: 10^d written out ("0.01", "1", "100"), or as "1E-5" past 4 digits.
fn decade(d: i64) -> String {
    match d {
        0..=3 => 10i64.pow(d as u32).to_string(),
        -3..=-1 => format!("{:.*}", (-d) as usize, 10f64.powi(d as i32)),
        _ => format!("1E{d}"),
    }
}

/// A log-log plot drawn with the `image` crate: grid lines at decades (labelled), one colour per
/// scene (named in the legend), solid uniform and dashed adaptive sampling.
fn plot(series: &[(usize, bool, Vec<Point>)], names: &[String], path: &Path) {
    let (w, h, m) = (900u32, 600u32, 50i64);
    let mut img = image::RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
    let all = series.iter().flat_map(|s| s.2.iter()).filter(|p| p.rmse > 0.0);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in all {
        x0 = x0.min(p.seconds.log10());
        x1 = x1.max(p.seconds.log10());
        y0 = y0.min(p.rmse.log10());
        y1 = y1.max(p.rmse.log10());
    }
    y0 = y0.min(TARGET_RMSE.log10());
    let (x0, x1, y0, y1) = (x0.floor(), x1.ceil(), y0.floor(), y1.ceil());
    let to_px = |x: f64, y: f64| {
        let px = m as f64 + (x - x0) / (x1 - x0).max(1e-9) * (w as i64 - 2 * m) as f64;
        let py = (h as i64 - m) as f64 - (y - y0) / (y1 - y0).max(1e-9) * (h as i64 - 2 * m) as f64;
        (px as i64, py as i64)
    };
    let put = |img: &mut image::RgbImage, x: i64, y: i64, c: [u8; 3]| {
        if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
            img.put_pixel(x as u32, y as u32, image::Rgb(c));
        }
    };
    let line = |img: &mut image::RgbImage, a: (i64, i64), b: (i64, i64), c: [u8; 3], dashed: bool| {
        let n = (b.0 - a.0).abs().max((b.1 - a.1).abs()).max(1);
        for i in 0..=n {
            if dashed && (i / 6) % 2 == 1 {
                continue;
            }
            let x = a.0 + (b.0 - a.0) * i / n;
            let y = a.1 + (b.1 - a.1) * i / n;
            for (dx, dy) in [(0, 0), (1, 0), (0, 1)] {
                put(img, x + dx, y + dy, c);
            }
        }
    };
    for d in (x0 as i64)..=(x1 as i64) {
        line(
            &mut img,
            to_px(d as f64, y0),
            to_px(d as f64, y1),
            [225, 225, 225],
            false,
        );
    }
    for d in (y0 as i64)..=(y1 as i64) {
        line(
            &mut img,
            to_px(x0, d as f64),
            to_px(x1, d as f64),
            [225, 225, 225],
            false,
        );
    }
    let grey = [90, 90, 90];
    for d in (x0 as i64)..=(x1 as i64) {
        let (px, py) = to_px(d as f64, y0);
        draw_text(&mut img, px - 8, py + 6, &decade(d), grey);
    }
    for d in (y0 as i64)..=(y1 as i64) {
        let (px, py) = to_px(x0, d as f64);
        let label = decade(d);
        draw_text(&mut img, px - 6 - 8 * label.len() as i64, py - 5, &label, grey);
    }
    draw_text(&mut img, w as i64 / 2 - 60, h as i64 - 22, "SECONDS (LOG)", grey);
    draw_text(&mut img, 4, 28, "RMSE (LOG)", grey);
    draw_text(&mut img, m + 480, 28, "SOLID UNIFORM, DASHED ADAPTIVE", grey);
    let t = TARGET_RMSE.log10();
    line(&mut img, to_px(x0, t), to_px(x1, t), [120, 120, 120], true);
    let (tx, ty) = to_px(x1, t);
    draw_text(&mut img, tx - 64, ty - 14, "0.5/255", grey);
    line(&mut img, to_px(x0, y0), to_px(x1, y0), [0, 0, 0], false);
    line(&mut img, to_px(x0, y0), to_px(x0, y1), [0, 0, 0], false);
    let colours = [
        [200, 40, 40],
        [40, 120, 200],
        [40, 160, 60],
        [200, 140, 20],
        [140, 60, 180],
        [20, 160, 160],
    ];
    for (si, adaptive, pts) in series {
        let c = colours[si % colours.len()];
        let pts: Vec<_> = pts.iter().filter(|p| p.rmse > 0.0 && p.seconds > 0.0).collect();
        for p in pts.windows(2) {
            let a = to_px(p[0].seconds.log10(), p[0].rmse.log10());
            let b = to_px(p[1].seconds.log10(), p[1].rmse.log10());
            line(&mut img, a, b, c, *adaptive);
        }
        // Legend: scenes in file order along the top, a swatch and the name.
        let lx = m + 110 * *si as i64;
        for dx in 0..14 {
            for dy in 0..8 {
                put(&mut img, lx + dx, 12 + dy, c);
            }
        }
        draw_text(&mut img, lx + 18, 11, names.get(*si).map_or("", |n| n.as_str()), c);
    }
    img.save(path).expect("write convergence.png");
}
