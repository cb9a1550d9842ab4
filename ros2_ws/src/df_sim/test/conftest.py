from pathlib import Path

import numpy as np
import pytest

from df_common.terrain import beam_map_data, load_map, parse_map

REPO = Path(__file__).resolve().parents[4]
MAPS = REPO / "maps"


@pytest.fixture(scope="session")
def beam_map():
    path = MAPS / "beam_0.15.yaml"
    return load_map(path) if path.is_file() else parse_map(beam_map_data(0.15), "beam_0.15")


@pytest.fixture(scope="session")
def flat_map():
    path = MAPS / "flat.yaml"
    if path.is_file():
        return load_map(path)
    return parse_map({"format": "df_map/1", "name": "flat", "floor": {"height": 0.0, "walkable": True},
                      "surfaces": [], "start": {"x": 0.0, "y": 0.0, "yaw": 0.0}, "goal": {"x": 1.0}})


@pytest.fixture(scope="session")
def stand():
    from df_sim.stand_controller import StandController
    return StandController()


@pytest.fixture(scope="session")
def run_stand(stand):
    def run(sim, ticks):
        """Step `ticks` control ticks answering every state with the stand command; returns the
        base height after each."""
        z = np.empty(ticks)
        for k in range(ticks):
            sim.set_command(stand.command(sim.robot_state()))
            sim.step_control()
            z[k] = sim.true_state().position[2]
        return z
    return run
