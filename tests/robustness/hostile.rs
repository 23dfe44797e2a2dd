//! The hostile-input corpus: every hand-written file under `tests/hostile/` and a set of
//! generated ones (truncations, mutations, random bytes, special files) go through the library
//! loader and through the real `glint render` binary. Each must end in a normal error (naming
//! the file) or a rendered image: zero panics, zero hangs, zero crashes.
//!
//! Hand-written files state what they must do on their first line (`# expect: render` or
//! `# expect: error SUBSTRING|SUBSTRING`); files that cannot carry a comment are listed in
//! `tests/hostile/scenes/EXPECT`; the glTF files of `tests/hostile/gltf/` (written by
//! `scripts/make_hostile_gltf.py`) in `tests/hostile/gltf/EXPECT`. Generated files may do
//! either, but the library and the binary must agree.
//!
//! More generated mutants: `GLINT_HOSTILE_MUTANTS=2000 cargo test --test robustness hostile:: -- --nocapture`.

#[path = "hostile/generate.rs"]
mod hostile_generate;
#[path = "hostile/support.rs"]
mod hostile_support;

use hostile_generate::generated_cases;
use hostile_support::{Case, Expect, Outcome, hand_written_cases, run_binary, run_library};

#[test]
fn every_hostile_file_ends_in_an_error_or_an_image() {
    let mut cases = hand_written_cases();
    let hand = cases.len();
    cases.extend(generated_cases());
    let generated = cases.len() - hand;

    let mut failures = Vec::new();
    let mut lib_counts = [0usize; 2];
    let mut bin_counts = [0usize; 2];
    let (mut panics, mut hangs, mut crashes) = (0usize, 0usize, 0usize);
    for (i, case) in cases.iter().enumerate() {
        let lib = run_library(case);
        let bin = run_binary(case, i);
        for o in [&lib, &bin] {
            match o {
                Outcome::Panic(_) => panics += 1,
                Outcome::Hang => hangs += 1,
                Outcome::Crash(_) => crashes += 1,
                _ => {}
            }
        }
        match &lib {
            Outcome::Error(_) => lib_counts[0] += 1,
            Outcome::Rendered => lib_counts[1] += 1,
            _ => {}
        }
        match &bin {
            Outcome::Error(_) => bin_counts[0] += 1,
            Outcome::Rendered => bin_counts[1] += 1,
            _ => {}
        }
        if let Err(why) = check(case, &lib, &bin) {
            failures.push(format!("{}: {why}", case.label()));
        }
    }
    println!(
        "hostile corpus: {} files tried ({hand} hand-written, {generated} generated)\n  \
         library loader: {} errors, {} loaded\n  glint render:   {} error exits, {} rendered images\n  \
         panics: {panics}, hangs: {hangs}, crashes: {crashes}, expectation failures: {}",
        cases.len(),
        lib_counts[0],
        lib_counts[1],
        bin_counts[0],
        bin_counts[1],
        failures.len()
    );
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// Checks one case's two outcomes against its expectation.
fn check(case: &Case, lib: &Outcome, bin: &Outcome) -> Result<(), String> {
    for (who, o) in [("library", lib), ("glint render", bin)] {
        match o {
            Outcome::Panic(m) => return Err(format!("{who} panicked: {m}")),
            Outcome::Hang => return Err(format!("{who} did not finish (hang)")),
            Outcome::Crash(m) => return Err(format!("{who} crashed: {m}")),
            Outcome::Error(m) if !m.contains(&case.name_in_messages()) => {
                return Err(format!("{who} error does not name the file: {m}"));
            }
            _ => {}
        }
    }
    match (&case.expect, lib, bin) {
        (Expect::Render, Outcome::Rendered, Outcome::Rendered) => Ok(()),
        (Expect::Error(subs), Outcome::Error(lm), Outcome::Error(bm)) => {
            for s in subs {
                if !lm.contains(s.as_str()) {
                    return Err(format!("library error lacks '{s}': {lm}"));
                }
                if !case.is_obj() && !bm.contains(s.as_str()) {
                    return Err(format!("glint render error lacks '{s}': {bm}"));
                }
            }
            Ok(())
        }
        (Expect::Any, Outcome::Rendered, Outcome::Rendered) | (Expect::Any, Outcome::Error(_), Outcome::Error(_)) => {
            Ok(())
        }
        (e, l, b) => Err(format!("expected {e:?}, library gave {l:?}, glint render gave {b:?}")),
    }
}

/// Writes `n` copies of `f 1 2 3` after three vertices, streaming (the file is large).
fn write_face_file(path: &std::path::Path, n: usize) {
    use std::io::Write;
    let mut w = std::io::BufWriter::new(std::fs::File::create(path).expect("create"));
    w.write_all(b"v 0 0 0\nv 1 0 0\nv 0 1 0\n").expect("write");
    for _ in 0..n {
        w.write_all(b"f 1 2 3\n").expect("write");
    }
    w.flush().expect("flush");
}

#[test]
fn a_large_obj_reports_progress_to_completion() {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("progress.obj");
    write_face_file(&path, 400_000); // 3.2 MB
    let reports = std::sync::Mutex::new(Vec::new());
    let limits = glint::scene::obj::ObjLimits::default();
    let mesh = glint::scene::obj::load_obj_file_with(&path, &limits, &|f| reports.lock().expect("lock").push(f))
        .expect("loads");
    assert_eq!(mesh.triangles.len(), 400_000);
    let r = reports.into_inner().expect("lock");
    assert!(r.len() >= 3, "{r:?}");
    assert!(r.windows(2).all(|w| w[0] <= w[1]), "monotonic: {r:?}");
    assert_eq!(r.last(), Some(&1.0));
}

/// Peak resident memory of this process, from /proc (Linux), in bytes.
fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// A file one triangle over the real limit (160 MB on disk): refused at the line that
/// crosses it, with the limit in the message, and with bounded memory. Heavy, so ignored:
/// `cargo test --release --test robustness hostile::huge_obj -- --ignored`.
#[test]
#[ignore = "writes a 160 MB file and loads 20 million triangles"]
fn huge_obj_is_refused_at_the_triangle_limit() {
    use glint::scene::obj::{MAX_TRIANGLES, ObjLimits, load_obj_file_with};
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("huge.obj");
    write_face_file(&path, MAX_TRIANGLES + 1);
    let calls = std::sync::atomic::AtomicUsize::new(0);
    let e = load_obj_file_with(&path, &ObjLimits::default(), &|_| {
        calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .expect_err("over the limit");
    let _ = std::fs::remove_file(&path);
    assert_eq!(e.line, Some(3 + MAX_TRIANGLES + 1), "{e}");
    assert!(
        e.message.contains(&format!("more than {MAX_TRIANGLES} triangles")),
        "{e}"
    );
    let calls = calls.into_inner();
    assert!(calls >= 50, "progress reported {calls} times");
    // The mesh arrays at the limit: 36 bytes a triangle, up to twice that while vectors grow.
    let peak = peak_rss().unwrap_or(0);
    println!(
        "huge OBJ: refused at line {:?}; {calls} progress reports; peak memory {:.2} GiB",
        e.line,
        peak as f64 / (1u64 << 30) as f64
    );
    assert!(
        peak < 2 * 36 * MAX_TRIANGLES as u64 + (256 << 20),
        "peak memory {peak} bytes"
    );
}
