//! Saves and exports are atomic: an interrupted write (a writer that fails or panics half
//! way, or a process killed mid-write) leaves the previous file intact, byte for byte.

use glint::image_io::{save_image, temporary_path, write_atomically, write_atomically_with};
use glint::scene_desc::{SceneDesc, load_scene_file, parse_scene_str, save_scene_file};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

const OLD: &[u8] = b"the previous, complete file\n";

fn folder(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("atomic").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("folder");
    d
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("list")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_writer_that_fails_half_way_leaves_the_old_file() {
    let dir = folder("fails");
    let target = dir.join("scene.toml");
    std::fs::write(&target, OLD).expect("old");
    let r = write_atomically_with(&target, |f| {
        f.write_all(b"half of the new con")?;
        Err(std::io::Error::other("disk on fire"))
    });
    assert!(r.is_err());
    assert_eq!(std::fs::read(&target).expect("read"), OLD);
    assert_eq!(entries(&dir), ["scene.toml"], "the temporary file is removed");
}

#[test]
fn a_writer_that_panics_half_way_leaves_the_old_file() {
    let dir = folder("panics");
    let target = dir.join("image.png");
    std::fs::write(&target, OLD).expect("old");
    let r = std::panic::catch_unwind(|| {
        let _ = write_atomically_with(&target, |f| {
            f.write_all(&[0u8; 100_000])?;
            panic!("encoder bug mid-write");
        });
    });
    assert!(r.is_err(), "the panic propagates");
    assert_eq!(std::fs::read(&target).expect("read"), OLD);
    assert_eq!(entries(&dir), ["image.png"], "the temporary file is removed on unwind");
}

#[test]
fn a_write_into_a_missing_folder_fails_and_creates_nothing() {
    let dir = folder("missing");
    let target = dir.join("no/such/folder/out.png");
    assert!(write_atomically(&target, b"x").is_err());
    assert!(entries(&dir).is_empty());
}

#[test]
fn a_complete_write_replaces_the_file_and_leaves_no_temporary() {
    let dir = folder("complete");
    let target = dir.join("out.txt");
    std::fs::write(&target, OLD).expect("old");
    write_atomically(&target, b"new").expect("write");
    assert_eq!(std::fs::read(&target).expect("read"), b"new");
    assert_eq!(entries(&dir), ["out.txt"]);

    // The same through the scene and image savers.
    let scene = dir.join("s.toml");
    let desc: SceneDesc = parse_scene_str(
        "[camera]\nposition = [0.0, 0.0, 3.0]\nlook_at = [0.0, 0.0, 0.0]\n",
        &scene,
    )
    .expect("parse");
    save_scene_file(&desc, &scene).expect("save scene");
    assert_eq!(load_scene_file(&scene).expect("reload"), desc);
    let png = dir.join("i.png");
    save_image(&png, &[glam::Vec3::splat(0.5); 6], 3, 2, 0.0).expect("save png");
    assert_eq!(entries(&dir), ["i.png", "out.txt", "s.toml"]);
}

/// Not a test on its own: the child process of the kill test below. It starts an atomic
/// write of a large file, signals that it is mid-write, and blocks until it is killed.
#[test]
#[ignore = "helper process for a_process_killed_mid_write_leaves_the_old_file"]
fn child_killed_mid_write() {
    let Ok(target) = std::env::var("GLINT_ATOMIC_CHILD_TARGET") else {
        return;
    };
    let target = PathBuf::from(target);
    let _ = write_atomically_with(&target, |f| {
        f.write_all(&vec![b'N'; 1 << 20])?;
        f.flush()?;
        std::fs::write(target.with_extension("midwrite"), b"")?;
        loop {
            std::thread::sleep(Duration::from_secs(1));
        }
    });
}

#[test]
fn a_process_killed_mid_write_leaves_the_old_file() {
    let dir = folder("killed");
    let target = dir.join("scene.toml");
    std::fs::write(&target, OLD).expect("old");
    let mut child = Command::new(std::env::current_exe().expect("test binary"))
        .args([
            "--ignored",
            "--exact",
            "atomic_write::child_killed_mid_write",
            "--nocapture",
        ])
        .env("GLINT_ATOMIC_CHILD_TARGET", &target)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn child");
    let marker = target.with_extension("midwrite");
    // Wait (without a deadline: the child cannot finish on its own) until it is mid-write.
    while !marker.exists() {
        if let Some(status) = child.try_wait().expect("wait") {
            panic!("child exited early: {status}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().expect("kill");
    let status = child.wait().expect("reap");
    assert!(!status.success());

    assert_eq!(std::fs::read(&target).expect("read"), OLD, "the target is untouched");
    // The kill really was mid-write: the child's temporary holds its partial data.
    let leftovers: Vec<String> = entries(&dir).into_iter().filter(|n| n.ends_with(".tmp")).collect();
    assert_eq!(leftovers.len(), 1, "{leftovers:?}");
    let partial = std::fs::metadata(dir.join(&leftovers[0])).expect("temporary").len();
    assert_eq!(partial, 1 << 20);
    // A later save still works, and uses its own temporary.
    write_atomically(&target, b"after the crash").expect("write");
    assert_eq!(std::fs::read(&target).expect("read"), b"after the crash");
    assert!(!temporary_path(&target).exists());
}
