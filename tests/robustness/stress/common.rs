//! Shared helpers of the stress suite: the figure report, a small deterministic RNG, generated
//! OBJ meshes, and scene building / rendering through the public API.

use glam::{DVec3, Vec3};
use glint::scene::{Scene, SceneBuilder, SceneSource};
use glint::scene_desc::parse_scene_str;
use glint::tracer::{RayCounters, RenderOptions, render_image};
use serde_json::Value;
use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

/// `target/stress/` (or `$CARGO_TARGET_DIR/stress/`).
pub fn stress_dir() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target"));
    target.join("stress")
}

/// Prints a test's figures and merges them into `target/stress/report.json` under `key`.
///
/// Tests run on parallel threads (and the ignored heavy ones may run in another process), so
/// each test writes its own part file and the merge into `report.json` happens under an
/// exclusive file lock, then lands through an atomic rename.
pub fn record(key: &str, figures: Value) {
    println!(
        "[stress] {key}: {}",
        serde_json::to_string_pretty(&figures).expect("json")
    );
    let dir = stress_dir();
    let parts = dir.join("parts");
    fs::create_dir_all(&parts).expect("create target/stress/parts");
    let part = parts.join(format!("{key}.json"));
    let tmp = parts.join(format!("{key}.json.tmp"));
    fs::write(&tmp, serde_json::to_vec_pretty(&figures).expect("json")).expect("write part");
    fs::rename(&tmp, &part).expect("rename part");

    let lock = fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(dir.join("report.lock"))
        .expect("open lock file");
    lock.lock().expect("lock report");
    let mut merged = BTreeMap::new();
    for entry in fs::read_dir(&parts).expect("read parts") {
        let path = entry.expect("dir entry").path();
        if path.extension().and_then(|e| e.to_str()) != Some("json") {
            continue;
        }
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default()
            .to_string();
        if let Ok(v) = fs::read(&path)
            .map_err(|_| ())
            .and_then(|b| serde_json::from_slice::<Value>(&b).map_err(|_| ()))
        {
            merged.insert(name, v);
        }
    }
    let out = dir.join("report.json.tmp");
    fs::write(&out, serde_json::to_vec_pretty(&merged).expect("json")).expect("write report");
    fs::rename(&out, dir.join("report.json")).expect("rename report");
    lock.unlock().expect("unlock report");
}

/// SplitMix64: a tiny deterministic generator, so every figure is reproducible.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed ^ 0x9e37_79b9_7f4a_7c15)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    pub fn f32(&mut self) -> f32 {
        self.f64() as f32
    }
    /// Uniform on the unit sphere.
    pub fn dir(&mut self) -> DVec3 {
        let z = 2.0 * self.f64() - 1.0;
        let phi = std::f64::consts::TAU * self.f64();
        let s = (1.0 - z * z).max(0.0).sqrt();
        DVec3::new(s * phi.cos(), s * phi.sin(), z)
    }
    /// Uniform in the unit ball.
    pub fn in_ball(&mut self) -> DVec3 {
        self.dir() * self.f64().cbrt()
    }
}

/// Quantiles and maximum of a sample (sorted in place).
pub fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    v[i]
}

/// A folder under `target/` for generated meshes and scenes.
pub fn asset_dir() -> PathBuf {
    let d = stress_dir().join("assets");
    fs::create_dir_all(&d).expect("create target/stress/assets");
    d
}

/// The repository's `assets/` folder.
pub fn repo_assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets")
}

/// A subdivided icosahedron of unit radius, outward winding, shared vertices.
pub fn icosphere(levels: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<DVec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut nf = Vec::with_capacity(f.len() * 4);
        let mut midpoint = |a: u32, b: u32, v: &mut Vec<DVec3>| -> u32 {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push(((v[a as usize] + v[b as usize]) * 0.5).normalize());
                (v.len() - 1) as u32
            })
        };
        for [a, b, c] in f {
            let ab = midpoint(a, b, &mut v);
            let bc = midpoint(b, c, &mut v);
            let ca = midpoint(c, a, &mut v);
            nf.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = nf;
    }
    (v.iter().map(|p| p.as_vec3()).collect(), f)
}

/// Writes an OBJ (positions, optional per-vertex normals, 0-based triangles) and returns its path.
pub fn write_obj(name: &str, p: &[Vec3], n: Option<&[Vec3]>, f: &[[u32; 3]]) -> PathBuf {
    let mut s = String::new();
    for v in p {
        s += &format!("v {:?} {:?} {:?}\n", v.x, v.y, v.z);
    }
    if let Some(n) = n {
        for v in n {
            s += &format!("vn {:?} {:?} {:?}\n", v.x, v.y, v.z);
        }
    }
    for t in f {
        let [a, b, c] = t.map(|i| i + 1);
        if n.is_some() {
            s += &format!("f {a}//{a} {b}//{b} {c}//{c}\n");
        } else {
            s += &format!("f {a} {b} {c}\n");
        }
    }
    write_asset(name, &s)
}

/// Writes `text` to `target/stress/assets/name`. Tests run in parallel and several write the
/// same file: write aside, then rename, so a reader never sees a half-written one.
pub fn write_asset(name: &str, text: &str) -> PathBuf {
    let path = asset_dir().join(name);
    let tmp = asset_dir().join(format!(
        "{name}.{}.{:?}.tmp",
        std::process::id(),
        std::thread::current().id()
    ));
    fs::write(&tmp, text).expect("write asset");
    fs::rename(&tmp, &path).expect("rename asset");
    path
}

/// Writes the icosphere OBJ (`levels` subdivisions) under `target/stress/assets/`.
pub fn icosphere_obj(levels: u32) -> PathBuf {
    let (p, f) = icosphere(levels);
    write_obj(&format!("icosphere{levels}.obj"), &p, None, &f)
}

/// Parses and builds a scene whose relative mesh paths resolve against `base_dir`.
pub fn build_scene(toml: &str, base_dir: &Path) -> Scene {
    let file = base_dir.join("stress.toml");
    let desc = parse_scene_str(toml, &file).unwrap_or_else(|e| panic!("scene parse: {e}\n{toml}"));
    let src = SceneSource {
        file,
        base_dir: base_dir.to_path_buf(),
        text: Some(toml.to_string()),
    };
    SceneBuilder::default()
        .build(&desc, &src)
        .unwrap_or_else(|e| panic!("scene build: {e}\n{toml}"))
}

/// Renders with the default options; returns the linear image and the counters.
pub fn render(scene: &Scene) -> (Vec<Vec3>, RayCounters) {
    render_with(scene, &RenderOptions::default())
}

pub fn render_with(scene: &Scene, opts: &RenderOptions) -> (Vec<Vec3>, RayCounters) {
    let out = render_image(scene, opts, &|_| {});
    (out.film.linear_image(), out.counters)
}

/// Formats an f32 for TOML without losing bits.
pub fn f(v: f32) -> String {
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

pub fn v3(v: Vec3) -> String {
    format!("[{}, {}, {}]", f(v.x), f(v.y), f(v.z))
}
