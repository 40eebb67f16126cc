#!/usr/bin/env bash
# Runs every fuzz target in fuzz/ (every [[bin]] of fuzz/Cargo.toml, as `cargo fuzz list` gives
# them: the scan-directory readers, torch_checkpoint and ros2_messages) for SECONDS seconds
# each (default 600), one after another, starting from the committed seeds in
# fuzz/corpus/<target>/. What libFuzzer finds goes to a
# scratch corpus (FUZZ_WORK, default fuzz/target/work/<target>), so the seeds stay as
# committed; a crash stops the script with its input in fuzz/artifacts/<target>/.
#
#   bash scripts/fuzz-all.sh            # 10 minutes per target
#   bash scripts/fuzz-all.sh 60 npy pose  # one minute each for two targets
#
# Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`).
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
seconds="${1:-600}"
shift || true
if [ "$#" -gt 0 ]; then
    targets=("$@")
else
    mapfile -t targets < <(cargo +nightly fuzz list)
fi
work="${FUZZ_WORK:-target/work}"
cargo +nightly fuzz build
for t in "${targets[@]}"; do
    mkdir -p "$work/$t"
    echo "== $t: ${seconds}s"
    set +e
    cargo +nightly fuzz run "$t" "$work/$t" "corpus/$t" -- \
        -max_total_time="$seconds" -print_final_stats=1 >"$work/$t.log" 2>&1
    status=$?
    set -e
    grep -E '^(Done |stat::number_of_executed_units|stat::peak_rss_mb|SUMMARY)' "$work/$t.log" || true
    if [ "$status" -ne 0 ]; then
        echo "$t: the fuzzer failed with status $status (log: fuzz/$work/$t.log)" >&2
        exit 1
    fi
done
