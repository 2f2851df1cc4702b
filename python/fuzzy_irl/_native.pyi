"""Type hints of the compiled part of fuzzy_irl (src/lib.rs)."""

from collections.abc import Mapping, Sequence
from os import PathLike
from typing import Optional, TypedDict, Union

class VariableInfo(TypedDict):
    name: str
    role: str
    unit: str
    lower: float
    upper: float
    precision: float

Readings = Sequence[Optional[float]]
Pose = tuple[float, float, float]
Segment = tuple[tuple[float, float], tuple[float, float]]

__version__: str

class Controller:
    """A learned rule base with the perception it was learned for."""

    @staticmethod
    def from_file(path: Union[str, PathLike[str]]) -> "Controller":
        """Reads a rules.json; FileNotFoundError if missing, ValueError if not a rules file."""
    @property
    def path(self) -> str: ...
    @property
    def rule_count(self) -> int: ...
    @property
    def inputs(self) -> list[VariableInfo]:
        """The input variables in order (names, units, universes)."""
    @property
    def outputs(self) -> list[VariableInfo]: ...
    @property
    def sonar(self) -> "Sonar":
        """The ring the rules were learned with."""
    @property
    def control_period_s(self) -> float: ...
    def perceive(self, readings: Readings, velocity: float) -> dict[str, float]:
        """The inputs read from the ring's ranges (m from the transducer, None: no echo) at velocity m/s."""
    def act(self, readings: Readings, velocity: float) -> tuple[float, float]:
        """(linear_acceleration m/s², angular_velocity rad/s); (0, 0) when no rule fires."""
    def evaluate(self, inputs: Union[Mapping[str, float], Sequence[float]]) -> dict[str, Union[float, bool]]:
        """The rule base on one row, as `fuzzy-irl eval`: each output and `fired`."""

class Sonar:
    """The sonar ring's geometry and its readings in a map."""

    def __init__(self, rules: Optional[Union[str, PathLike[str]]] = None) -> None: ...
    @property
    def count(self) -> int: ...
    @property
    def angles_rad(self) -> list[float]:
        """Each sensor's axis, counter-clockwise from the heading, in the readings' order."""
    @property
    def mount_radius_m(self) -> float:
        """The sensors sit on the body's edge; ranges are from there."""
    @property
    def beam_width_rad(self) -> float: ...
    @property
    def rays_per_beam(self) -> int: ...
    @property
    def min_range_m(self) -> float: ...
    @property
    def max_range_m(self) -> float: ...
    @property
    def noise_sd_m(self) -> float: ...
    def readings(
        self, walls: Union["Map", Sequence[Segment]], pose: Pose, noise_seed: Optional[int] = None
    ) -> list[Optional[float]]:
        """One range per sensor at pose (x_m, y_m, heading_rad); noise-free unless noise_seed is given."""

class Map:
    """A map: walls, start, time limit."""

    @property
    def name(self) -> str: ...
    @property
    def max_time_s(self) -> float: ...
    @property
    def start(self) -> Pose: ...
    @property
    def walls(self) -> list[Segment]: ...

def load_map(name_or_path: str) -> Map:
    """`a`, `b`, `c`, `SUITE:K` (map K of a suite, from 0) or a map file (TOML)."""

class Run:
    """One run of the simulator stepped from Python (the Gymnasium environment's engine)."""

    def __init__(self, map: str, noise_seed: int = 1, run: int = 0, rules: Optional[str] = None) -> None: ...
    def reset(self) -> dict: ...
    def step(self, linear_acceleration: float, angular_velocity: float) -> dict: ...
    def metrics(self) -> dict: ...
    def path(self) -> list[tuple[float, float]]: ...
    @property
    def pose(self) -> Pose: ...
    @property
    def over(self) -> bool: ...
    @property
    def steps(self) -> int: ...
    @property
    def control_period_s(self) -> float: ...
    @property
    def max_velocity_m_s(self) -> float: ...
    @property
    def action_bounds(self) -> tuple[tuple[float, float], tuple[float, float]]: ...
    @property
    def sonar_shape(self) -> tuple[int, float]: ...
    @property
    def map_name(self) -> str: ...
