#!/usr/bin/env bash
# The fuzz campaign (docs/testing.md, "Fuzzing"): every cargo-fuzz target in
# fuzz/ for SECONDS each, JOBS at a time, then the corpus minimised in place.
#
#   scripts/fuzz.sh [SECONDS=300] [JOBS=2] [TARGET...]
#
# Installs what it needs: the nightly toolchain and cargo-fuzz. Seeds come
# from the shipped configs and maps, a tiny learn and refine run, and
# examples/fuzz_seeds.rs (messages). Logs: fuzz/logs/<target>.log; a crash
# is left in fuzz/artifacts/<target>/ and the script exits 1: copy it to
# fuzz/regressions/<target>/, where tests/fuzz_corpus.rs replays it.
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-300}
jobs=${2:-2}
shift $(( $# > 2 ? 2 : $# ))
targets=("$@")

rustup toolchain list | grep -q '^nightly' || rustup toolchain install nightly --profile minimal
command -v cargo-fuzz >/dev/null || cargo +stable install cargo-fuzz --locked
if [ ${#targets[@]} -eq 0 ]; then
    mapfile -t targets < <(cargo +nightly fuzz list)
fi

# Seeds.
corpus=fuzz/corpus
mkdir -p fuzz/logs
seed() { mkdir -p "$corpus/$1"; cp "$2" "$corpus/$1/seed-$(basename "$(dirname "$2")")-$(basename "$2")"; }
seed config_toml configs/wall_following.toml
seed study_toml configs/delta_study.toml
for f in configs/environments/*.toml configs/suites/*/*.toml; do seed environment_toml "$f"; done
cargo build --release --quiet
bin=target/release/fuzzy-irl
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$bin" learn --max-rules 3 --out "$tmp/learn" --quiet
seed rules_json "$tmp/learn/rules.json"
seed checkpoint_bin "$tmp/learn/checkpoint.bin"
mkdir -p "$tmp/suite"
cp configs/suites/training/train-00.toml "$tmp/suite/"
"$bin" refine --rules "$tmp/learn/rules.json" --suite "$tmp/suite" --generations 1 \
    --population 4 --runs 1 --out "$tmp/refine" --quiet
seed refine_checkpoint_bin "$tmp/refine/checkpoint.bin"
"$bin" study --config tests/data/small.toml --deltas 0.6,0.9 --seeds 1 --runs 1 --out "$tmp/study" --quiet
seed study_json "$tmp/study/study.json"
printf 'RD,DQ,orientation,LV\n0.5,2.7,0,0.3\n1.2,0.4,-200,0.6\n' > "$tmp/rows.csv"
seed eval_rows "$tmp/rows.csv"
cargo run --quiet --release --example fuzz_seeds

cargo +nightly fuzz build -O
run() {
    local t=$1
    cargo +nightly fuzz run -O "$t" "$corpus/$t" -- \
        -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
        > "fuzz/logs/$t.log" 2>&1
}
export -f run
export secs corpus
status=0
printf '%s\n' "${targets[@]}" | xargs -P "$jobs" -I{} bash -c 'run {}' || status=1
for t in "${targets[@]}"; do
    # Keep the fewest inputs that cover the target's edges (not every
    # counter bucket): a corpus small enough to commit and replay.
    cargo +nightly fuzz cmin -O "$t" "$corpus/$t" -- -set_cover_merge=1 -use_counters=0 \
        > "fuzz/logs/$t.cmin.log" 2>&1 || status=1
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "fuzz/logs/$t.log" | grep -o '[0-9]*$' || echo '?')
    crashes=$(find "fuzz/artifacts/$t" -type f 2>/dev/null | wc -l)
    echo "$t: $runs executions in ${secs} s, $(ls "$corpus/$t" | wc -l) corpus inputs, $crashes crash/timeout/oom artifacts"
done
exit $status
