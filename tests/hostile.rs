//! The hostile-input corpus: every hand-written file under `tests/hostile/` and a set of
//! generated ones (truncations, mutations, random bytes, special files) go through the library
//! loader and through the real `glint render` binary. Each must end in a normal error (naming
//! the file) or a rendered image: zero panics, zero hangs, zero crashes.
//!
//! Hand-written files state what they must do on their first line (`# expect: render` or
//! `# expect: error SUBSTRING|SUBSTRING`); files that cannot carry a comment are listed in
//! `tests/hostile/scenes/EXPECT`. Generated files may do either, but the library and the
//! binary must agree.
//!
//! More generated mutants: `GLINT_HOSTILE_MUTANTS=2000 cargo test --test hostile -- --nocapture`.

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
                if case.mesh.is_none() && !bm.contains(s.as_str()) {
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
