"""Shared fixtures: the 42-inch preset and its 50 s case runs, computed once per session."""
import pytest

from slung_sim.physics import cases
from slung_sim.physics.presets import ExperimentConfig, load_preset


@pytest.fixture(scope="session")
def base() -> ExperimentConfig:
    """The 42-inch CONEX preset: 30 deg start, 50 s at dt = 1 ms."""
    return load_preset("conex_42in")


@pytest.fixture(scope="session")
def harper() -> ExperimentConfig:
    """The Harper 7 x 9 ft preset."""
    return load_preset("conex_harper_7x9")


@pytest.fixture(scope="session")
def case_runs(base):
    """Cases 1 to 4 (paper and images walls), keyed by (case, wall model)."""
    runs = {(1, "none"): cases.run_case(1, base), (3, "none"): cases.run_case(3, base)}
    for model in ("paper", "images"):
        runs[(2, model)] = cases.run_case(2, base, wall_model=model)
        runs[(4, model)] = cases.run_case(4, base, wall_model=model)
    return runs
