//! The proptest runner shared by the fuzz tests (`tests/robustness/fuzz_*.rs`): case counts from `GLINT_FUZZ_CASES`,
//! a deterministic seed unless `GLINT_FUZZ_SEED` is set, and the printed figure (inputs
//! tried, failures).

use proptest::strategy::Strategy;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseResult, TestRng, TestRunner};
use std::sync::atomic::{AtomicUsize, Ordering};

/// `default` cases, or `GLINT_FUZZ_CASES` when set (the long CI run).
pub fn cases(default: u32) -> u32 {
    std::env::var("GLINT_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn runner(cases: u32) -> TestRunner {
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 4000,
        ..Config::default()
    };
    let rng = match std::env::var("GLINT_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse::<u64>().ok())
    {
        Some(seed) => {
            let mut bytes = [0u8; 32];
            bytes[..8].copy_from_slice(&seed.to_le_bytes());
            TestRng::from_seed(RngAlgorithm::ChaCha, &bytes)
        }
        None => TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    };
    TestRunner::new_with_rng(config, rng)
}

/// Runs `test` on `cases` inputs from `strategy`, prints the figure, and fails with the
/// (shrunk) failing input if any input fails or panics.
pub fn run<S: Strategy>(name: &str, strategy: S, default_cases: u32, test: impl Fn(S::Value) -> TestCaseResult)
where
    S::Value: std::fmt::Debug,
{
    let n = cases(default_cases);
    let tried = AtomicUsize::new(0);
    let result = runner(n).run(&strategy, |v| {
        tried.fetch_add(1, Ordering::Relaxed);
        test(v)
    });
    let failures = usize::from(result.is_err());
    println!(
        "fuzz {name}: {} inputs tried (including shrinking), {failures} failures",
        tried.load(Ordering::Relaxed)
    );
    if let Err(e) = result {
        panic!("fuzz {name} failed: {e}");
    }
}
