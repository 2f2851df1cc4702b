"""How fast the package drives a rule base from Python, against pyfuzzylite
running the FLL export of the same rule base on the same inputs, and how
many steps a second the Gymnasium environment takes; the ratios in one
run are what to compare (docs/benchmarking.md).

    scripts/python-tests.sh -q -k nothing      # builds the package into target/python-venv
    target/python-venv/bin/pip install "pyfuzzylite==8.*"
    target/python-venv/bin/python python/benches/bench_act.py [--rules examples/refined-rules.json] [--rows 20000]
"""

from __future__ import annotations

import argparse
import math
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

import fuzzy_irl
from fuzzy_irl.gym import WallFollowingEnv

ROOT = pathlib.Path(__file__).resolve().parents[2]


def best_of(n: int, f) -> float:
    """The fastest of `n` timings of `f()`, s."""
    best = math.inf
    for _ in range(n):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
    return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rules", default=str(ROOT / "examples" / "refined-rules.json"))
    ap.add_argument("--rows", type=int, default=20000)
    ap.add_argument("--bin", default=str(ROOT / "target" / "release" / "fuzzy-irl"))
    args = ap.parse_args()
    c = fuzzy_irl.Controller.from_file(args.rules)

    # The inputs: the readings along a run of the controller in (b).
    env = WallFollowingEnv(map="b", rules=args.rules)
    obs, info = env.reset()
    sensed = []
    while len(sensed) < args.rows:
        sensed.append((info["readings"], info["velocity"]))
        obs, r, te, tr, info = env.step(np.array(c.act(info["readings"], info["velocity"])))
        if te or tr:
            obs, info = env.reset(options={"run": len(sensed) % 7})
    names = [v["name"] for v in c.inputs]
    rows = [[c.perceive(r, v)[n] for n in names] for r, v in sensed]

    t_act = best_of(3, lambda: [c.act(r, v) for r, v in sensed]) / len(sensed)
    t_eval = best_of(3, lambda: [c.evaluate(x) for x in rows]) / len(rows)

    t_fl = None
    try:
        import fuzzylite as fl

        with tempfile.TemporaryDirectory() as d:
            fll = pathlib.Path(d) / "rules.fll"
            subprocess.run([args.bin, "export", "--rules", args.rules, "--format", "fll", "--out", fll], check=True)
            engine = fl.FllImporter().from_string(fll.read_text())
        ins = [engine.input_variable(n) for n in names]
        outs = engine.output_variables

        # pyfuzzylite is some thousand times slower: a slice of the rows.
        fl_rows = rows[: min(len(rows), 500)]

        def run_fl():
            for x in fl_rows:
                for var, value in zip(ins, x):
                    var.value = value
                engine.process()
                [o.value for o in outs]

        t_fl = best_of(3, run_fl) / len(fl_rows)
    except ImportError:
        print("pyfuzzylite is not installed: pip install 'pyfuzzylite==8.*' for its row", file=sys.stderr)

    env = WallFollowingEnv(map="a", rules=args.rules)
    zero = np.zeros(2)

    def run_env():
        env.reset()
        for _ in range(args.rows):
            obs, r, te, tr, info = env.step(zero)
            if te or tr:
                env.reset()

    t_env = best_of(3, run_env) / args.rows

    print(f"rule base: {args.rules} ({c.rule_count} rules), {len(rows)} inputs from a run in (b)")
    print(f"Controller.act (perception + inference): {t_act * 1e6:8.2f} us per call")
    print(f"Controller.evaluate (inference):         {t_eval * 1e6:8.2f} us per call")
    if t_fl is not None:
        print(f"pyfuzzylite on the FLL export:           {t_fl * 1e6:8.2f} us per row  ({t_fl / t_eval:.0f}x evaluate, {t_fl / t_act:.0f}x act)")
    print(f"WallFollowingEnv.step:                   {1 / t_env:8.0f} steps per second")
    return 0


if __name__ == "__main__":
    sys.exit(main())
