#!/usr/bin/env bash
# Short CI run of the cargo-fuzz targets (needs nightly and `cargo install cargo-fuzz`).
# Usage: fuzz/run.sh [SECONDS_PER_TARGET]   (default 60). Seeds come from tests/hostile;
# a crash leaves its input in fuzz/artifacts/TARGET/ and makes this script fail.
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-60}"
mkdir -p fuzz/corpus/scene fuzz/corpus/obj
cargo +nightly fuzz run scene fuzz/corpus/scene tests/hostile/scenes -- \
    -max_total_time="$secs" -rss_limit_mb=4096 -max_len=65536
cargo +nightly fuzz run obj fuzz/corpus/obj tests/hostile/meshes -- \
    -max_total_time="$secs" -rss_limit_mb=4096 -max_len=65536
