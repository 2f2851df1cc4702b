"""A Gymnasium environment of the wall-following task: the project's own
simulator (robot, sonar, perception, route), stepped from Python.

``gymnasium.make("fuzzy_irl/WallFollowing-v0", map="a", noise_seed=1, run=0)``

- **Observation**: ``float32[17]``, the 16 sonar ranges in the ring's order
  (m from the transducer; **no echo reads as the sonar's maximum
  range**) and the velocity (m/s). ``info["readings"]`` holds the same
  ranges with ``None`` for no echo: that is what ``Controller.act`` takes
  (a maximum-range echo is not the same reading as none).
- **Action**: ``float32[2]``, (linear acceleration m/s², angular velocity
  rad/s) within the configuration's output universes; an action outside
  them raises ``ValueError``.
- **Reward**: the paper's SF (eqs. 9–12) of the state after the step,
  against the step's reference (51 cm, or half a narrower passage) and
  target velocity; 0 on a collision.
- **terminated** on a collision or a completed lap (round the map's route
  and back at the start), **truncated** at the map's time limit.
- ``info``: ``readings``, ``velocity``, ``perceived`` (RD, LD, FD,
  orientation in tenths of a degree, LV, as the perception computes them
  from the readings), ``rd_m``, ``reference_m``, ``rd_error_m`` (true,
  after the step), and at the end of a run ``metrics`` (as a run of
  ``fuzzy-irl simulate``'s ``metrics.json``).

Run ``run`` with ``noise_seed`` S draws the sonar noise of run ``run`` of
``fuzzy-irl simulate --seed S``, so driven by ``Controller.act`` it is that
run, step for step. ``reset(seed=...)`` sets the noise seed (Gymnasium's
seeding); ``options={"run": k}`` picks another run.
"""

from __future__ import annotations

from typing import Any, Optional

import gymnasium
import numpy as np
from gymnasium import spaces

from ._native import Run

ENV_ID = "fuzzy_irl/WallFollowing-v0"


class WallFollowingEnv(gymnasium.Env):
    """Wall following in a fuzzy-irl map (see the module's docstring)."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        map: str = "a",
        noise_seed: int = 1,
        run: int = 0,
        rules: Optional[str] = None,
        render_mode: Optional[str] = None,
    ) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode: expected None (no rendering), got {render_mode!r}")
        self._map, self._rules = map, rules
        self._noise_seed, self._run_index = int(noise_seed), int(run)
        self._run = Run(map, self._noise_seed, self._run_index, rules)
        count, max_range = self._run.sonar_shape
        self._max_range = max_range
        v_max = self._run.max_velocity_m_s
        self.observation_space = spaces.Box(
            low=np.zeros(count + 1, dtype=np.float32),
            high=np.array([max_range] * count + [v_max], dtype=np.float32),
            dtype=np.float32,
        )
        (a_lo, a_hi), (w_lo, w_hi) = self._run.action_bounds
        self.action_space = spaces.Box(
            low=np.array([a_lo, w_lo], dtype=np.float32),
            high=np.array([a_hi, w_hi], dtype=np.float32),
            dtype=np.float32,
        )
        self._over = True

    def _observation(self, sensed: dict) -> np.ndarray:
        ranges = [self._max_range if r is None else min(r, self._max_range) for r in sensed["readings"]]
        return np.array(ranges + [sensed["velocity"]], dtype=np.float32)

    @staticmethod
    def _info(sensed: dict) -> dict[str, Any]:
        return {k: sensed[k] for k in ("readings", "velocity", "perceived") if k in sensed}

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        run = self._run_index
        if options and "run" in options:
            run = int(options["run"])
        if seed is not None or run != self._run_index:
            self._noise_seed = int(seed) if seed is not None else self._noise_seed
            self._run_index = run
            self._run = Run(self._map, self._noise_seed, self._run_index, self._rules)
        sensed = self._run.reset()
        self._over = False
        return self._observation(sensed), self._info(sensed)

    def step(self, action):
        if self._over:
            raise RuntimeError("step: the run is over; call reset() first")
        a, w = (float(x) for x in np.asarray(action, dtype=np.float64).reshape(2))
        out = self._run.step(a, w)
        terminated, truncated = bool(out["terminated"]), bool(out["truncated"])
        info = self._info(out)
        for k in ("rd_m", "reference_m", "rd_error_m", "collided", "completed"):
            info[k] = out[k]
        if terminated or truncated:
            self._over = True
            info["metrics"] = self._run.metrics()
        return self._observation(out), float(out["reward"]), terminated, truncated, info

    @property
    def pose(self) -> tuple[float, float, float]:
        """The robot's true pose (x_m, y_m, heading_rad)."""
        return self._run.pose

    def path(self) -> list[tuple[float, float]]:
        """The run's path so far, one point per control step (the start first), m."""
        return self._run.path()


def register() -> None:
    """Registers ``fuzzy_irl/WallFollowing-v0`` with Gymnasium (done on import)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="fuzzy_irl.gym:WallFollowingEnv")


register()
