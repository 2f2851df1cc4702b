#!/usr/bin/env bash
# Cross-checks `fuzzy-irl export --format fll` against fuzzylite itself:
# installs pyfuzzylite 8 in a throw-away virtual environment, learns rule
# bases with the default config and configs/front.toml (or takes
# RULES=path/to/rules.json), exports
# it to FLL with each conjunction, and compares fuzzylite's outputs with
# `fuzzy-irl eval` on N random inputs (default 5000). Exit 0 when every
# output agrees to within 1e-9 wherever a rule fires.
#
#   scripts/fll-crosscheck.sh [N]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
n=${1:-5000}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

python=${PYTHON:-python3}
command -v "$python" >/dev/null || { echo "fll-crosscheck: needs python3 (with venv and pip)" >&2; exit 2; }
echo "fll-crosscheck: installing pyfuzzylite 8 in $work/venv"
"$python" -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet --disable-pip-version-check "pyfuzzylite==8.*"

cargo build --release --quiet --manifest-path "$root/Cargo.toml" --bin fuzzy-irl
# Where cargo put it: CARGO_TARGET_DIR (relative to here) if set.
target_dir=${CARGO_TARGET_DIR:-$root/target}
case $target_dir in /*) ;; *) target_dir="$PWD/$target_dir" ;; esac
bin="$target_dir/release/fuzzy-irl"
rule_bases=${RULES:-}
if [ -z "$rule_bases" ]; then
  # A complete rule base, the first 30 rules of one (inputs where no rule
  # fires must give 0 in fuzzylite too), and the first 200 rules of a
  # five-input one (configs/front.toml: the paper's four and FD).
  echo "fll-crosscheck: learning rule bases with the default config and configs/front.toml"
  "$bin" learn --quiet --out "$work/full"
  "$bin" learn --quiet --delta 0.5 --max-rules 30 --out "$work/partial"
  "$bin" learn --quiet --config "$root/configs/front.toml" --max-rules 200 --out "$work/five"
  rule_bases="$work/full/rules.json $work/partial/rules.json $work/five/rules.json"
fi
for rules in $rule_bases; do
  echo "fll-crosscheck: $rules"
  for conjunction in product min; do
    "$bin" export --rules "$rules" --format fll --conjunction "$conjunction" --out "$work/rules.fll"
    "$work/venv/bin/python" "$root/scripts/fll_crosscheck.py" "$rules" "$work/rules.fll" "$bin" "$conjunction" "$n"
  done
done
echo "fll-crosscheck: fuzzylite and fuzzy-irl agree"
