"""Compares fuzzy-irl's inference with fuzzylite's on an exported FLL file.

Usage: fll_crosscheck.py RULES_JSON FLL_FILE FUZZY_IRL_BIN CONJUNCTION [N]

Draws N input rows (seeded): 80 % uniform over each input's universe
widened by 10 % on both sides (to exercise the clamping of inputs), 20 %
on the grid points of Table 1 (which are the terms' vertices). Runs
`fuzzy-irl eval` on them and fuzzylite (pyfuzzylite) on the FLL file, and
checks: where a rule fires, both outputs agree to within 1e-9; where no
rule fires, both give 0 (the FLL's `default: 0`, eval's zero command, with
`fired` 0). Exits 1 on any disagreement.
"""

import json
import subprocess
import sys

import numpy as np
import fuzzylite as fl

TOLERANCE = 1e-9


def main() -> int:
    rules_path, fll_path, binary, conjunction = sys.argv[1:5]
    n = int(sys.argv[5]) if len(sys.argv) > 5 else 5000
    rules = json.load(open(rules_path))
    inputs = [v for v in rules["variables"] if v["role"] == "input"]
    outputs = [v for v in rules["variables"] if v["role"] == "output"]

    rng = np.random.default_rng(20261213)
    columns = []
    for v in inputs:
        lo, hi, p = v["lower"], v["upper"], v["precision"]
        pad = 0.1 * (hi - lo)
        x = rng.uniform(lo - pad, hi + pad, n)
        on_grid = rng.random(n) < 0.2
        steps = int(round((hi - lo) / p))
        x[on_grid] = np.round(lo + p * rng.integers(0, steps + 1, on_grid.sum()), 9)
        columns.append(x)
    x = np.column_stack(columns)
    csv = ",".join(v["name"] for v in inputs) + "\n"
    csv += "\n".join(",".join(repr(float(c)) for c in row) for row in x) + "\n"

    ours = subprocess.run(
        [binary, "eval", "--rules", rules_path, "--conjunction", conjunction],
        input=csv, capture_output=True, text=True, check=True,
    ).stdout.strip().splitlines()
    header = ours[0].split(",")
    ours = np.array([[float(f) for f in line.split(",")] for line in ours[1:]])
    fired = ours[:, header.index("fired")] == 1

    engine = fl.FllImporter().from_file(fll_path)
    for j, v in enumerate(inputs):
        engine.input_variable(v["name"]).value = x[:, j]
    engine.process()

    bad = 0
    for v in outputs:
        theirs = np.atleast_1d(engine.output_variable(v["name"]).value)
        mine = ours[:, header.index(v["name"])]
        diff = np.abs(theirs[fired] - mine[fired])
        worst = float(np.nanmax(diff)) if diff.size else 0.0
        mismatched = int(np.sum(~(diff <= TOLERANCE)))
        not_zero = int(np.sum(theirs[~fired] != 0.0)) + int(np.sum(mine[~fired] != 0.0))
        print(
            f"{conjunction:>7} {v['name']}: {int(fired.sum())} of {n} rows fire, "
            f"max |fuzzylite - fuzzy-irl| = {worst:.3g}, "
            f"{mismatched} beyond {TOLERANCE:g}; "
            f"{not_zero} outputs of the {int((~fired).sum())} rows without a rule are not 0"
        )
        bad += mismatched + not_zero
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
