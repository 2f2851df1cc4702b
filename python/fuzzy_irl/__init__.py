"""fuzzy_irl: a fuzzy wall-following controller learned by fuzzy-irl, with
the project's own sonar perception.

A learned ``rules.json`` is driven from the 16 sonar ranges exactly as the
project's simulator drives it: ``Controller.act(readings, velocity)``
computes the perception (the right and left wall fits, the front
distance, the nearest-sensor fallback) and the rule base's command. The
package wraps the Rust library (PyO3); nothing is computed twice.

    >>> import fuzzy_irl
    >>> c = fuzzy_irl.Controller.from_file("out/reproduce/refine/rules.json")
    >>> m = fuzzy_irl.load_map("a")
    >>> readings = c.sonar.readings(m, m.start)
    >>> c.perceive(readings, 0.0)          # {'RD': ..., 'DQ': ..., ...}
    >>> c.act(readings, 0.0)               # (linear_acceleration, angular_velocity)

With Gymnasium installed, importing the package registers
``fuzzy_irl/WallFollowing-v0`` (``fuzzy_irl.gym.WallFollowingEnv``).
"""

from ._native import Controller, Map, Run, Sonar, load_map, __version__

__all__ = ["Controller", "Map", "Run", "Sonar", "load_map", "__version__"]

try:  # The Gymnasium environment, when Gymnasium is installed.
    from . import gym as _gym  # noqa: F401  (registers fuzzy_irl/WallFollowing-v0)
except ImportError:  # pragma: no cover - gymnasium is optional
    pass
