"""The Gymnasium environment: the checker, and a run driven by the
controller equal to the same run of `fuzzy-irl simulate`."""

import json
import math
import subprocess

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import fuzzy_irl
from fuzzy_irl.gym import ENV_ID, WallFollowingEnv


def rounded_cm(v: float) -> int:
    """Rust's `(v * 100.0).round() as i32`: half away from zero."""
    x = v * 100.0
    return int(math.copysign(math.floor(abs(x) + 0.5), x))


def test_the_environment_passes_gymnasiums_checker():
    env = gymnasium.make(ENV_ID, map="a", noise_seed=3)
    check_env(env.unwrapped)
    obs, info = env.reset(seed=5)
    assert env.observation_space.contains(obs)
    assert len(info["readings"]) == 16 and "perceived" in info
    for _ in range(20):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert 0.0 <= reward <= 1.0
        if terminated or truncated:
            break


@pytest.mark.parametrize("map_name,seed", [("a", 1), ("c", 7)])
def test_driven_by_the_controller_it_is_run_0_of_simulate(
    map_name, seed, root, example_rules, fuzzy_irl_bin, tmp_path
):
    out = tmp_path / "sim"
    subprocess.run(
        [
            fuzzy_irl_bin, "simulate", "--rules", example_rules,
            "--env", root / "configs" / "environments" / f"{map_name}.toml",
            "--seed", str(seed), "--runs", "1", "--out", out, "--quiet",
        ],
        check=True,
    )
    paths = json.loads((out / "paths.json").read_text())["envs"][0]["runs"][0]["points_cm"]
    want = json.loads((out / "metrics.json").read_text())["runs"][0]

    c = fuzzy_irl.Controller.from_file(example_rules)
    env = gymnasium.make(ENV_ID, map=map_name, noise_seed=seed, run=0, rules=str(example_rules))
    obs, info = env.reset()
    centres = [env.unwrapped.pose[:2]]
    steps = 0
    while True:
        action = np.array(c.act(info["readings"], info["velocity"]), dtype=np.float64)
        obs, reward, terminated, truncated, info = env.unwrapped.step(action)
        steps += 1
        centres.append(env.unwrapped.pose[:2])
        if terminated or truncated:
            break
    assert steps == want["steps"] == len(paths) - 1
    assert [[rounded_cm(x), rounded_cm(y)] for x, y in centres] == paths
    got = info["metrics"]
    assert got["completed"] == want["completed"]
    assert got["collisions"] == want["collisions"]
    for k in ("rd_error_cm", "avg_velocity_cm_s", "avg_rd_cm", "time_s"):
        assert abs(got[k] - want[k]) <= 1e-9, k
    assert terminated == (want["completed"] or want["collisions"] > 0)


def test_bad_actions_and_maps_raise():
    env = WallFollowingEnv(map="b")
    env.reset()
    (a_lo, a_hi), _ = env.unwrapped._run.action_bounds
    with pytest.raises(ValueError, match="outputs' universes"):
        env.step(np.array([a_hi * 2 + 1.0, 0.0]))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([float("nan"), 0.0]))
    with pytest.raises(FileNotFoundError, match="nosuch"):
        WallFollowingEnv(map="nosuch")
    with pytest.raises(ValueError, match="render_mode"):
        WallFollowingEnv(render_mode="human")
    with pytest.raises(RuntimeError, match="reset"):
        WallFollowingEnv(map="a").step(np.zeros(2))


def test_perceive_is_the_simulators_perception_over_a_run(example_rules):
    """Over a whole run, `Controller.perceive` on the environment's raw
    readings gives the inputs the simulator's own perception gave (the
    environment's `info["perceived"]`, read as the controller reads it:
    distances capped at their universe's upper end, DQ = LD / RD)."""
    c = fuzzy_irl.Controller.from_file(example_rules)
    upper = {v["name"]: v["upper"] for v in c.inputs}
    env = WallFollowingEnv(map="b", noise_seed=2, rules=str(example_rules))
    obs, info = env.reset()
    steps = 0
    while True:
        got = c.perceive(info["readings"], info["velocity"])
        p = info["perceived"]
        rd = min(p["RD"], upper["RD"])
        dq = upper["DQ"] if not math.isfinite(p["LD"]) or p["RD"] <= 1e-9 else min(max(p["LD"] / p["RD"], 0.0), upper["DQ"])
        assert got == {"RD": rd, "DQ": dq, "orientation": p["orientation"], "LV": p["LV"]}, steps
        obs, reward, terminated, truncated, info = env.step(np.array(c.act(info["readings"], info["velocity"])))
        steps += 1
        if terminated or truncated:
            break
    assert steps > 100
