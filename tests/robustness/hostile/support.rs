//! The corpus runner's parts: collecting hand-written cases, generating the others, and
//! running one case through the library and through `glint render` with a hang guard.

use glint::scene::Scene;
use glint::scene::obj::load_obj_file;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A run that takes longer than this is reported as a hang. It is a hang detector, not a
/// speed assertion: every corpus file finishes in well under a second.
const HANG_LIMIT: Duration = Duration::from_secs(180);

/// What a case must do.
#[derive(Clone, Debug, PartialEq)]
pub enum Expect {
    Render,
    /// An error whose message contains every substring.
    Error(Vec<String>),
    /// Either, as long as the library and the binary agree (generated inputs).
    Any,
}

impl Expect {
    fn parse(s: &str) -> Expect {
        let s = s.trim();
        if s == "render" {
            return Expect::Render;
        }
        let subs = s.strip_prefix("error").unwrap_or(s).trim();
        Expect::Error(
            subs.split('|')
                .map(str::trim)
                .filter(|p| !p.is_empty())
                .map(String::from)
                .collect(),
        )
    }
}

/// One input: a scene file (for OBJ and glTF cases, a generated scene wrapping the mesh).
pub struct Case {
    pub scene: PathBuf,
    pub mesh: Option<PathBuf>,
    pub expect: Expect,
}

impl Case {
    pub fn label(&self) -> String {
        self.mesh.as_ref().unwrap_or(&self.scene).display().to_string()
    }
    /// Whether the case is an OBJ (whose library message also carries the OBJ reader's own).
    pub fn is_obj(&self) -> bool {
        self.mesh
            .as_ref()
            .is_some_and(|m| m.extension().and_then(|e| e.to_str()) == Some("obj"))
    }
    /// The file name every error message must contain.
    pub fn name_in_messages(&self) -> String {
        self.scene
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    }
}

/// How a run ended.
#[derive(Debug)]
pub enum Outcome {
    Rendered,
    Error(String),
    Panic(String),
    Hang,
    Crash(String),
}

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/hostile")
}

fn header_expect(bytes: &[u8]) -> Option<Expect> {
    let text = String::from_utf8_lossy(bytes);
    let first = text.trim_start_matches('\u{feff}').lines().next()?.to_string();
    first.strip_prefix("# expect:").map(Expect::parse)
}

/// A scene wrapping one OBJ, so it also goes through `glint render`.
pub fn wrap_mesh(dir: &Path, obj: &Path, stem: &str) -> PathBuf {
    let scene = dir.join(format!("{stem}.wrap.toml"));
    let text = format!(
        "[camera]\nposition = [0.5, 0.5, 4.0]\nlook_at = [0.3, 0.3, 0.0]\n[render]\nwidth = 24\nheight = 16\nspp = 1\n\
         [[lights]]\nkind = \"point\"\nposition = [1.0, 3.0, 4.0]\nintensity = 30.0\n\
         [[objects]]\nkind = \"mesh\"\nshading = \"smooth\"\npath = {}\n",
        toml_string(&obj.display().to_string())
    );
    std::fs::write(&scene, text).expect("write wrapper");
    scene
}

fn toml_string(s: &str) -> String {
    let escaped: String = s
        .chars()
        .flat_map(|c| match c {
            '"' => vec!['\\', '"'],
            '\\' => vec!['\\', '\\'],
            c => vec![c],
        })
        .collect();
    format!("\"{escaped}\"")
}

/// Every file in `tests/hostile/scenes`, `tests/hostile/meshes` and `tests/hostile/gltf`.
pub fn hand_written_cases() -> Vec<Case> {
    let dir = corpus_dir();
    let wrap_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("hostile-wrapped");
    std::fs::create_dir_all(&wrap_dir).expect("wrap folder");
    let listed = expect_list(&dir.join("scenes/EXPECT"));
    let mut cases = Vec::new();
    for entry in sorted_files(&dir.join("scenes")) {
        let name = entry.file_name().and_then(|n| n.to_str()).unwrap_or("").to_string();
        if name == "EXPECT" {
            continue;
        }
        let bytes = std::fs::read(&entry).expect("read corpus file");
        let expect = listed
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, e)| e.clone())
            .or_else(|| header_expect(&bytes))
            .unwrap_or_else(|| panic!("{name}: no '# expect:' line and not in EXPECT"));
        cases.push(Case {
            scene: entry,
            mesh: None,
            expect,
        });
    }
    for entry in sorted_files(&dir.join("meshes")) {
        if entry.extension().and_then(|e| e.to_str()) != Some("obj") {
            continue;
        }
        let bytes = std::fs::read(&entry).expect("read corpus file");
        let expect = header_expect(&bytes).unwrap_or_else(|| panic!("{}: no '# expect:' line", entry.display()));
        let stem = entry.file_stem().and_then(|s| s.to_str()).unwrap_or("mesh").to_string();
        cases.push(Case {
            scene: wrap_mesh(&wrap_dir, &entry, &stem),
            mesh: Some(entry),
            expect,
        });
    }
    let gltf_listed = expect_list(&dir.join("gltf/EXPECT"));
    for entry in sorted_files(&dir.join("gltf")) {
        let name = entry.file_name().and_then(|n| n.to_str()).unwrap_or("").to_string();
        if name == "EXPECT" {
            continue;
        }
        let expect = gltf_listed
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, e)| e.clone())
            .unwrap_or_else(|| panic!("{name}: not in gltf/EXPECT"));
        let stem = name.replace('.', "_");
        cases.push(Case {
            scene: wrap_mesh(&wrap_dir, &entry, &stem),
            mesh: Some(entry),
            expect,
        });
    }
    cases
}

/// The `NAME<tab>EXPECTATION` lines of an EXPECT file.
fn expect_list(path: &Path) -> Vec<(String, Expect)> {
    std::fs::read_to_string(path)
        .expect("EXPECT list")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .filter_map(|l| l.split_once('\t'))
        .map(|(n, e)| (n.to_string(), Expect::parse(e)))
        .collect()
}

fn sorted_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("corpus folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    v.sort();
    v
}

/// Loads the case through the library (and its OBJ directly), in a thread with the hang
/// guard; a panic is caught by the join.
pub fn run_library(case: &Case) -> Outcome {
    let scene = case.scene.clone();
    let mesh = case.mesh.clone();
    let (tx, rx) = std::sync::mpsc::channel();
    let worker = std::thread::Builder::new()
        .name("hostile-load".into())
        .spawn(move || {
            let obj = mesh.filter(|m| m.extension().and_then(|e| e.to_str()) == Some("obj"));
            let obj_message = obj.map(|m| match load_obj_file(&m) {
                Ok(_) => String::new(),
                Err(e) => e.to_string(),
            });
            let outcome = match Scene::load(&scene) {
                Ok(_) => Outcome::Rendered,
                Err(e) => Outcome::Error(format!("{e}\n{}", obj_message.unwrap_or_default())),
            };
            let _ = tx.send(outcome);
        })
        .expect("spawn");
    match rx.recv_timeout(HANG_LIMIT) {
        Ok(o) => {
            let _ = worker.join();
            o
        }
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => Outcome::Hang,
        Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => match worker.join() {
            Err(p) => Outcome::Panic(panic_text(&p)),
            Ok(()) => Outcome::Crash("loader thread ended without a result".into()),
        },
    }
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<String>()
        .cloned()
        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "(non-string panic)".into())
}

/// Runs `glint render SCENE -o OUT.png --quiet`, killing it after [`HANG_LIMIT`].
pub fn run_binary(case: &Case, index: usize) -> Outcome {
    let out_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("hostile-out");
    std::fs::create_dir_all(&out_dir).expect("out folder");
    let out = out_dir.join(format!("{index}.png"));
    let _ = std::fs::remove_file(&out);
    let mut child = Command::new(env!("CARGO_BIN_EXE_glint"))
        .arg("render")
        .arg(&case.scene)
        .arg("-o")
        .arg(&out)
        .arg("--quiet")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn glint");
    let mut stderr = child.stderr.take().expect("stderr pipe");
    // Drained on a thread so a chatty child cannot block on a full pipe.
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break Some(s),
            Ok(None) if start.elapsed() > HANG_LIMIT => {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(2)),
            Err(e) => panic!("waiting for glint: {e}"),
        }
    };
    let err = reader.join().unwrap_or_default();
    let Some(status) = status else { return Outcome::Hang };
    if status.code() == Some(101) || err.contains("panicked") {
        return Outcome::Panic(err);
    }
    match status.code() {
        Some(0) if std::fs::metadata(&out).is_ok_and(|m| m.len() > 0) => Outcome::Rendered,
        Some(0) => Outcome::Crash(format!("exit 0 but no image written; stderr: {err}")),
        Some(1 | 2) if !err.trim().is_empty() => Outcome::Error(err),
        Some(c) => Outcome::Crash(format!("exit status {c}; stderr: {err}")),
        None => {
            use std::os::unix::process::ExitStatusExt;
            Outcome::Crash(format!("killed by signal {:?}; stderr: {err}", status.signal()))
        }
    }
}
