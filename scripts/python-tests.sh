#!/usr/bin/env bash
# Builds the Python package (python/, PyO3 + maturin) into a virtual
# environment of its own and runs its tests (pytest). Fails, never skips,
# when the package cannot be built. Needs `cargo build --release` first
# (the tests compare the package with the fuzzy-irl binary).
#   scripts/python-tests.sh [pytest args...]
# FUZZY_IRL_VENV: the environment (default target/python-venv).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
venv=${FUZZY_IRL_VENV:-$root/target/python-venv}
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "pytest>=7" "gymnasium>=1.0,<2" "numpy>=1.24" "ir-sim>=2.10,<3"
# The extension builds into the project's target/ (release), so it shares
# the dependencies the workspace built with the same flags.
CARGO_TARGET_DIR="$root/target" "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps ./python
"$venv/bin/python" -m pytest -q python/tests "$@"
