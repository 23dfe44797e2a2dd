//! Generated hostile inputs: truncations and mutations of a valid scene and OBJ, random
//! bytes, special files (a folder, a FIFO, a device, an unreadable file), oversized files
//! (sparse, so they cost no disk), deep nesting and endless lines. Deterministic: the same
//! seed gives the same files. `GLINT_HOSTILE_MUTANTS` sets the number of mutants of each.

use super::hostile_support::{Case, Expect, wrap_mesh};
use std::path::{Path, PathBuf};

/// A small deterministic generator (xorshift64*), so failures reproduce.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const SCENE_TOKENS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1e39",
    "1e-39",
    "\"\"",
    "[]",
    "{}",
    "[[objects]]",
    "[render]",
    "[[materials]]",
    "=",
    "\"",
    "'",
    "\\",
    "\0",
    "#",
    "\n",
    "true",
    ",",
    "]",
    "[",
    "\u{202e}",
    "\u{feff}",
    "kind = \"mesh\"",
    "material = \"nope\"",
    "radius = 0.0",
    "up = [0.0, 0.0, -1.0]",
    "vfov_deg = 180.0",
];
const OBJ_TOKENS: &[&str] = &[
    "0",
    "-1",
    "-99",
    "99999",
    "nan",
    "inf",
    "/",
    "//",
    " ",
    "\n",
    "f ",
    "v ",
    "vn ",
    "l ",
    "p ",
    "f 1\n",
    "f 0 0 0\n",
    "f -1 -2 -3\n",
    "usemtl x\n",
    "mtllib missing.mtl\n",
    "o\n",
    "\0",
    "#",
    "\\\n",
    "1e39",
];

const GLTF_TOKENS: &[&str] = &[
    "0",
    "-1",
    "1e39",
    "99",
    "4294967295",
    "null",
    "\"\"",
    "[]",
    "{}",
    ",",
    "]",
    "}",
    "\"mesh\": 0,",
    "\"children\": [0],",
    "\"byteOffset\": 40,",
    "\"count\": 1000000,",
    "\"mode\": 5,",
    "\"type\": \"MAT4\",",
    "\"componentType\": 5121,",
    "\"byteStride\": 4,",
    "\"attributes\": {\"POSITION\": 9},",
    "\"images\": [{\"bufferView\": 0}, {}], \"textures\": [{\"source\": 1}],",
    "\"cameras\": [{\"type\": \"orthographic\", \"perspective\": {\"yfov\": 1}}],",
    "\"sparse\": {\"count\": 2, \"indices\": {\"bufferView\": 1, \"componentType\": 5123}, \"values\": {\"bufferView\": 0}},",
];

/// The base scene the scene mutants start from (`MESH` is replaced by the OBJ's path).
const BASE_SCENE: &str = r#"[camera]
position = [0.0, 1.0, 5.0]
look_at = [0.0, 0.5, 0.0]
vfov_deg = 45.0

[render]
width = 24
height = 16
spp = 1
max_depth = 4
background = [0.1, 0.1, 0.2]

[[materials]]
name = "shiny"
kind = "blinn_phong"
albedo = [0.7, 0.2, 0.2]
specular = [0.5, 0.5, 0.5]
shininess = 64.0

[[materials]]
name = "glass"
transparency = 0.9
ior = 1.5

[[lights]]
kind = "point"
position = [2.0, 4.0, 3.0]
intensity = 40.0

[[lights]]
kind = "directional"
direction = [-1.0, -1.0, -0.5]
intensity = 1.5

[[objects]]
kind = "sphere"
material = "shiny"
center = [-0.8, 0.5, 0.0]
radius = 0.5

[[objects]]
kind = "sphere"
material = "glass"
center = [0.8, 0.5, 0.0]
radius = 0.5
scale = 1.5

[[objects]]
kind = "mesh"
path = MESH
shading = "smooth"
rotate_deg = [0.0, 30.0, 0.0]
translate = [0.0, 0.0, -1.0]
"#;

/// The base OBJ the OBJ mutants start from: quads, triangles, an n-gon, normals, texture
/// coordinates, a material library, groups and relative indices.
const BASE_OBJ: &str = "# base\nmtllib base.mtl\no cube\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 -1\nvn 0 0 1\nvn 0 -1 0\nusemtl red\nf 1/1/1 4/2/1 3/3/1 2/1/1\nf 5//2 6//2 7//2 8//2\n\
g side\nusemtl white\nf 1 2 6 5\nf -7 -3 -2 -6\ns 1\nf 4 8 7\nf 4 7 3\nf 1 5 8 4\nv 0.5 1.5 0.5\nf 3 7 -1\n";
const BASE_MTL: &str = "newmtl red\nKd 0.8 0.1 0.1\nnewmtl white\nKd 0.8 0.8 0.8\nKs 0.2 0.2 0.2\nNs 20\n";

fn mutant_count() -> usize {
    std::env::var("GLINT_HOSTILE_MUTANTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(120)
}

/// Applies 1-4 random edits: replace or delete a byte range, insert a token, duplicate,
/// drop or swap lines.
pub fn mutate(base: &[u8], tokens: &[&str], rng: &mut Rng) -> Vec<u8> {
    let mut b = base.to_vec();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(b.len() + 1);
        match rng.below(6) {
            0 if !b.is_empty() => {
                let i = at.min(b.len() - 1);
                b[i] = rng.next() as u8;
            }
            1 => {
                let end = (at + 1 + rng.below(16)).min(b.len());
                b.drain(at.min(end)..end);
            }
            2 | 3 => {
                let t = tokens[rng.below(tokens.len())].as_bytes();
                b.splice(at..at, t.iter().copied());
            }
            _ => {
                let text = String::from_utf8_lossy(&b).into_owned();
                let mut lines: Vec<&str> = text.lines().collect();
                if lines.len() > 1 {
                    let (i, j) = (rng.below(lines.len()), rng.below(lines.len()));
                    match rng.below(3) {
                        0 => lines.swap(i, j),
                        1 => {
                            lines.remove(i);
                        }
                        _ => lines.insert(i, lines[j]),
                    }
                }
                b = (lines.join("\n") + "\n").into_bytes();
            }
        }
    }
    b
}

fn gen_dir() -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("hostile-gen");
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("generated folder");
    d
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).expect("write generated file");
    p
}

fn error(subs: &[&str]) -> Expect {
    Expect::Error(subs.iter().map(|s| s.to_string()).collect())
}

fn scene_case(scene: PathBuf, expect: Expect) -> Case {
    Case {
        scene,
        mesh: None,
        expect,
    }
}

fn mesh_case(dir: &Path, obj: PathBuf, expect: Expect) -> Case {
    let stem = obj
        .file_name()
        .and_then(|s| s.to_str())
        .unwrap_or("mesh")
        .replace('.', "_");
    Case {
        scene: wrap_mesh(dir, &obj, &stem),
        mesh: Some(obj),
        expect,
    }
}

/// All generated cases.
pub fn generated_cases() -> Vec<Case> {
    let dir = gen_dir();
    let mut rng = Rng::new(6);
    let mut cases = Vec::new();
    let base_obj = write(&dir, "base.obj", BASE_OBJ.as_bytes());
    write(&dir, "base.mtl", BASE_MTL.as_bytes());
    let base_scene = BASE_SCENE.replace("MESH", &format!("{:?}", base_obj.display().to_string()));
    cases.push(scene_case(
        write(&dir, "base.toml", base_scene.as_bytes()),
        Expect::Render,
    ));
    cases.push(mesh_case(&dir, base_obj.clone(), Expect::Render));

    // Every truncation point a few bytes apart: mid-key, mid-string, mid-array, mid-table.
    for cut in (0..base_scene.len()).step_by(11) {
        let p = write(&dir, &format!("truncated_{cut:04}.toml"), &base_scene.as_bytes()[..cut]);
        cases.push(scene_case(p, Expect::Any));
    }
    for cut in (0..BASE_OBJ.len()).step_by(23) {
        let p = write(&dir, &format!("truncated_{cut:04}.obj"), &BASE_OBJ.as_bytes()[..cut]);
        cases.push(mesh_case(&dir, p, Expect::Any));
    }
    let n = mutant_count();
    for i in 0..n {
        let m = mutate(base_scene.as_bytes(), SCENE_TOKENS, &mut rng);
        cases.push(scene_case(write(&dir, &format!("mutant_{i:05}.toml"), &m), Expect::Any));
    }
    for i in 0..n {
        let m = mutate(BASE_OBJ.as_bytes(), OBJ_TOKENS, &mut rng);
        let p = write(&dir, &format!("mutant_{i:05}.obj"), &m);
        cases.push(mesh_case(&dir, p, Expect::Any));
    }
    for i in 0..4 {
        let len = 64 << (3 * i);
        let bytes: Vec<u8> = (0..len).map(|_| rng.next() as u8).collect();
        cases.push(scene_case(write(&dir, &format!("random_{i}.toml"), &bytes), error(&[])));
        let p = write(&dir, &format!("random_{i}.obj"), &bytes);
        cases.push(mesh_case(&dir, p, error(&[])));
    }
    cases.extend(gltf_cases(&dir, n, &mut rng));
    cases.extend(structural_cases(&dir));
    cases.extend(special_file_cases(&dir));
    cases
}

/// Truncations of a valid GLB, mutants of a valid glTF, a deep node chain and deep JSON.
fn gltf_cases(dir: &Path, n: usize, rng: &mut Rng) -> Vec<Case> {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/hostile/gltf");
    let glb = std::fs::read(corpus.join("valid_triangle.glb")).expect("valid GLB");
    let gltf = std::fs::read(corpus.join("valid_triangle.gltf")).expect("valid glTF");
    let mut cases = Vec::new();
    for cut in (0..glb.len()).step_by(29) {
        let p = write(dir, &format!("truncated_{cut:04}.glb"), &glb[..cut]);
        cases.push(mesh_case(dir, p, Expect::Any));
    }
    for i in 0..n / 2 {
        let m = mutate(&gltf, GLTF_TOKENS, rng);
        let p = write(dir, &format!("mutant_{i:05}.gltf"), &m);
        cases.push(mesh_case(dir, p, Expect::Any));
    }
    // A chain of 20000 nodes, the last holding the mesh: walked without recursion.
    let mut v: serde_json::Value = serde_json::from_slice(&gltf).expect("valid JSON");
    let chain: Vec<serde_json::Value> = (0..20_000)
        .map(|i| {
            if i == 19_999 {
                serde_json::json!({"mesh": 0})
            } else {
                serde_json::json!({"children": [i + 1], "translation": [0.0, 0.0, 0.0]})
            }
        })
        .collect();
    v["nodes"] = serde_json::Value::Array(chain);
    v["scenes"] = serde_json::json!([{"nodes": [0]}]);
    let p = write(dir, "node_chain.gltf", v.to_string().as_bytes());
    cases.push(mesh_case(dir, p, Expect::Render));
    let nested = format!(
        "{{\"asset\": {{\"version\": \"2.0\"}}, \"extras\": {}{}}}",
        "[".repeat(5000),
        "]".repeat(5000)
    );
    let p = write(dir, "deep_json.gltf", nested.as_bytes());
    cases.push(mesh_case(dir, p, error(&["deep_json.gltf"])));
    cases
}

/// Deep nesting, endless lines, oversized (sparse) files, a large valid mesh.
fn structural_cases(dir: &Path) -> Vec<Case> {
    let mut cases = Vec::new();
    let depth = 5000;
    let nested = format!("x = {}{}\n", "[".repeat(depth), "]".repeat(depth));
    cases.push(scene_case(
        write(dir, "deep_arrays.toml", nested.as_bytes()),
        error(&[]),
    ));
    let tables = format!("x = {}1{}\n", "{a = ".repeat(depth), "}".repeat(depth));
    cases.push(scene_case(
        write(dir, "deep_tables.toml", tables.as_bytes()),
        error(&[]),
    ));
    let long = format!(
        "[camera]\nposition = [0.0, 0.0, 1.0]\nlook_at = [0.0, 0.0, 0.0]\nnote = \"{}\"\n",
        "a".repeat(8 << 20)
    );
    cases.push(scene_case(
        write(dir, "long_string.toml", long.as_bytes()),
        error(&["note"]),
    ));
    let obj_line = format!("v 0 0 0 {}\n", "0 ".repeat(1 << 20));
    let p = write(dir, "long_line.obj", obj_line.as_bytes());
    cases.push(mesh_case(dir, p, error(&["longer than"])));
    let no_newlines = "v 0 0 0 ".repeat(300_000);
    let p = write(dir, "no_newlines.obj", no_newlines.as_bytes());
    cases.push(mesh_case(dir, p, error(&["longer than"])));

    let sparse = |name: &str, len: u64| {
        let p = dir.join(name);
        std::fs::File::create(&p)
            .and_then(|f| f.set_len(len))
            .expect("sparse file");
        p
    };
    cases.push(scene_case(sparse("oversized.toml", 100 << 20), error(&["at most"])));
    let p = sparse("oversized.obj", 5 << 30);
    cases.push(mesh_case(dir, p, error(&["byte limit"])));

    // A 100k-triangle grid: the streaming path with progress reports, ending in an image.
    let n = 224;
    let mut grid = String::with_capacity(4 << 20);
    for y in 0..=n {
        for x in 0..=n {
            grid.push_str(&format!(
                "v {} {} {}\n",
                x as f32 / n as f32,
                y as f32 / n as f32,
                ((x * y) % 7) as f32 * 0.01
            ));
        }
    }
    for y in 0..n {
        for x in 0..n {
            let i = y * (n + 1) + x + 1;
            grid.push_str(&format!("f {} {} {} {}\n", i, i + 1, i + n + 2, i + n + 1));
        }
    }
    let p = write(dir, "grid_100k.obj", grid.as_bytes());
    cases.push(mesh_case(dir, p, Expect::Render));
    cases
}

/// A folder, a FIFO, devices, a missing file and an unreadable one, as scenes and as meshes.
fn special_file_cases(dir: &Path) -> Vec<Case> {
    let mut cases = Vec::new();
    let folder = dir.join("a_folder.toml");
    std::fs::create_dir_all(&folder).expect("folder");
    cases.push(scene_case(folder.clone(), error(&["directory"])));
    cases.push(mesh_case(dir, folder, error(&["directory"])));
    cases.push(scene_case(dir.join("missing.toml"), error(&["cannot open"])));

    let fifo = dir.join("fifo.toml");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success());
    if made {
        cases.push(scene_case(fifo.clone(), error(&["not a regular file"])));
        cases.push(mesh_case(dir, fifo, error(&["not a regular file"])));
    } else {
        println!("note: mkfifo unavailable; the FIFO cases are skipped");
    }
    for dev in ["/dev/zero", "/dev/null"] {
        if Path::new(dev).exists() {
            cases.push(scene_case(PathBuf::from(dev), error(&["not a regular file"])));
            cases.push(mesh_case(dir, PathBuf::from(dev), error(&["not a regular file"])));
        }
    }

    // Unreadable: permissions do not stop root, so when they do not bite, a file the kernel
    // refuses to read (/proc/self/mem at offset 0 fails with EIO) stands in for it.
    let locked = write(
        dir,
        "unreadable.toml",
        b"[camera]\nposition = [0, 0, 1]\nlook_at = [0, 0, 0]\n",
    );
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o000)).expect("chmod");
    if std::fs::File::open(&locked).is_err() {
        cases.push(scene_case(locked, error(&["cannot"])));
    } else {
        println!("note: running as root, chmod 000 does not make a file unreadable; using /proc/self/mem instead");
        if Path::new("/proc/self/mem").exists() {
            cases.push(scene_case(PathBuf::from("/proc/self/mem"), error(&["cannot read"])));
            cases.push(mesh_case(dir, PathBuf::from("/proc/self/mem"), error(&["cannot read"])));
        }
    }
    cases
}
