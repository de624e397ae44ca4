"""The 42-inch preset, loaded once per session."""
import pytest

from slung_sim.physics.presets import ExperimentConfig, load_preset


@pytest.fixture(scope="session")
def base() -> ExperimentConfig:
    """The 42-inch CONEX preset."""
    return load_preset("conex_42in")
