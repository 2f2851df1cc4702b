"""Shared fixtures: the repository's files and the fuzzy-irl binary."""

import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def root() -> pathlib.Path:
    return ROOT


@pytest.fixture(scope="session")
def example_rules() -> pathlib.Path:
    """The shipped example rule base (refined, four inputs)."""
    return ROOT / "examples" / "refined-rules.json"


@pytest.fixture(scope="session")
def fuzzy_irl_bin() -> pathlib.Path:
    """The command line, built by `cargo build --release` (required: the
    tests compare the package with it, so a missing binary fails)."""
    path = pathlib.Path(os.environ.get("FUZZY_IRL_BIN", ROOT / "target" / "release" / "fuzzy-irl"))
    assert path.is_file(), f"{path}: build it with `cargo build --release` (or set FUZZY_IRL_BIN)"
    return path
