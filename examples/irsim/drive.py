"""Drive a fuzzy-irl rule base in IR-SIM 2.x, headless.

    pip install ./python ir-sim        # from the repository's root
    python examples/irsim/drive.py [--rules examples/refined-rules.json] [--laps 1] [--picture irsim.png]

The robot reads IR-SIM's `lidar2d` (a full circle of beams from its
centre); this script turns the scan into the 16-sonar ring the rule base
was learned with (`fuzzy_irl.Sonar`: sensor k on the body's edge at
p_k = R (cos phi_k, sin phi_k), a cone of +-beam/2 about phi_k), then
`Controller.act` gives (linear acceleration, angular velocity), and the
acceleration is integrated over the control period into the velocity
IR-SIM takes (IR-SIM has no acceleration of its own).

How beams map to cones: every beam that hits (range below the lidar's
maximum) is an echo point e = rho (cos alpha, sin alpha) in the robot's
frame. Sensor k's reading is the distance |e - p_k| of the nearest echo
point whose direction from p_k lies within the cone (the angle between
e - p_k and phi_k at most beam/2), clamped below at the sonar's minimum
range; none within its maximum range is no echo (None). That is the
project's sonar (the nearest wall point within each cone, seen from the
sensor on the body's edge) sampled by the lidar's beams.

A lap is the project's: out more than 3 m from the start, then back
within 0.75 m. It prints laps, collisions, the mean |RD - ref| (RD and
LD as perceived, ref = min(0.51 m, (RD + LD) / 2)) and the mean
velocity, and saves a picture of the walls and the path.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import os
import pathlib
import sys

import numpy as np

import fuzzy_irl

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def sonar_from_scan(sonar: fuzzy_irl.Sonar, ranges: np.ndarray, angles: np.ndarray, range_max: float) -> list:
    """The ring's 16 readings from a lidar scan taken at the robot's centre."""
    hit = ranges < range_max - 1e-9
    ex = ranges[hit] * np.cos(angles[hit])
    ey = ranges[hit] * np.sin(angles[hit])
    half = sonar.beam_width_rad / 2.0
    out = []
    for phi in sonar.angles_rad:
        px, py = sonar.mount_radius_m * math.cos(phi), sonar.mount_radius_m * math.sin(phi)
        dx, dy = ex - px, ey - py
        dist = np.hypot(dx, dy)
        # The angle between e - p_k and the sensor's axis.
        cos, sin = math.cos(phi), math.sin(phi)
        off = np.abs(np.arctan2(dy * cos - dx * sin, dx * cos + dy * sin))
        inside = (off <= half) & (dist > 0)
        if not inside.any():
            out.append(None)
            continue
        r = float(dist[inside].min())
        out.append(None if r > sonar.max_range_m else max(r, sonar.min_range_m))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rules", default=str(ROOT / "examples" / "refined-rules.json"))
    ap.add_argument("--world", default=str(HERE / "world.yaml"))
    ap.add_argument("--laps", type=int, default=1, help="stop after this many laps")
    ap.add_argument("--max-time-s", type=float, default=300.0)
    ap.add_argument("--picture", default="irsim.png", help="where the picture goes")
    args = ap.parse_args(argv)

    # After the arguments (--help works without IR-SIM). Headless: IR-SIM
    # prints each window toolkit it fails to load on import; hushed.
    os.environ.setdefault("MPLBACKEND", "Agg")
    with contextlib.redirect_stdout(io.StringIO()):
        import irsim

    c = fuzzy_irl.Controller.from_file(args.rules)
    sonar = c.sonar
    env = irsim.make(args.world, display=False, disable_all_plot=True, log_level="ERROR")
    dt = env.step_time
    if abs(dt - c.control_period_s) > 1e-9:
        print(f"{args.world}: world.step_time {dt} s is not the rules' control period {c.control_period_s} s", file=sys.stderr)
        return 2
    lidar = env.robot.sensors[0]
    angles = np.asarray(lidar.angle_list, dtype=float)
    v_max = 0.61
    start = env.get_robot_state()[:2, 0].copy()
    v, laps, left, steps = 0.0, 0, False, 0
    path, errors, speeds = [tuple(start)], [], []
    collided = False
    while steps * dt < args.max_time_s and laps < args.laps:
        ranges = np.asarray(env.get_lidar_scan()["ranges"], dtype=float)
        readings = sonar_from_scan(sonar, ranges, angles, lidar.range_max)
        p = c.perceive(readings, v)
        a, w = c.act(readings, v)
        v = min(max(v + a * dt, 0.0), v_max)
        env.step([v, w])
        steps += 1
        state = env.get_robot_state()[:, 0]
        path.append((float(state[0]), float(state[1])))
        speeds.append(v)
        rd = p["RD"]
        ld = p["DQ"] * rd if "DQ" in p else float("inf")
        errors.append(abs(rd - min(0.51, (rd + ld) / 2.0)))
        if env.robot.collision or env.status == "Collision":
            collided = True
            break
        d = math.dist(state[:2], start)
        left |= d > 3.0
        if left and d < 0.75:
            laps += 1
            left = False
    mean_err = 100.0 * sum(errors) / max(len(errors), 1)
    mean_v = 100.0 * sum(speeds) / max(len(speeds), 1)
    print(
        f"{c.path}: {laps} lap(s), {int(collided)} collision(s), {steps * dt:.1f} s, "
        f"mean |RD - ref| {mean_err:.1f} cm, mean velocity {mean_v:.1f} cm/s"
    )
    save_picture(args.picture, args.world, path)
    print(f"wrote {args.picture}")
    return 0 if laps >= args.laps and not collided else 1


def save_picture(file: str, world: str, path: list) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import yaml

    spec = yaml.safe_load(pathlib.Path(world).read_text())
    fig, ax = plt.subplots(figsize=(8, 5))
    for o in spec["obstacle"]:
        xs, ys = zip(*o["shape"]["vertices"])
        ax.plot(xs, ys, color="black", linewidth=2)
    xs, ys = zip(*path)
    ax.plot(xs, ys, color="tab:blue", linewidth=1)
    ax.plot(xs[0], ys[0], "o", color="tab:green")
    ax.set_aspect("equal")
    ax.set_title("fuzzy-irl rule base driven in IR-SIM")
    fig.savefig(file, dpi=100, bbox_inches="tight")
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
