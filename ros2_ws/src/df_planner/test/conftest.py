"""Shared fixtures of the df_planner tests: the maps, one Pinocchio model, robot states, and an
independent check that a foot fits on the terrain (sampled on the TerrainMap itself, not the raster)."""

import math
import os
from pathlib import Path

import numpy as np
import pytest

from df_common.go2_model import load_pinocchio_model, standing_configuration
from df_common.rotations import rpy_to_quat
from df_common.terrain import beam_map_data, load_map, parse_map
from df_common.types import RobotState

MAPS = Path(os.environ.get("DF_MAPS_DIR", Path(__file__).resolve().parents[4] / "maps"))
FOOT_RADIUS = 0.022


@pytest.fixture(scope="session")
def maps_dir():
    assert (MAPS / "beam_0.15.yaml").is_file(), f"maps not found in {MAPS} (set DF_MAPS_DIR)"
    return MAPS


@pytest.fixture(scope="session")
def beam_map(maps_dir):
    return load_map(maps_dir / "beam_0.15.yaml")


@pytest.fixture(scope="session")
def gap_map():
    """The beam scene with a 0.2 m gap in the beam (x 1.2 .. 1.4) above a non-walkable floor."""
    data = beam_map_data(0.15)
    beam = data["surfaces"][1]
    first = dict(beam, name="beam_a", x=[0.0, 1.2])
    second = dict(beam, name="beam_b", x=[1.4, 3.0])
    data["surfaces"] = [data["surfaces"][0], first, second, data["surfaces"][2]]
    data["name"] = "beam_0.15_gap"
    return parse_map(data, "gap map (test)")


@pytest.fixture(scope="session")
def go2_model():
    return load_pinocchio_model()


@pytest.fixture(scope="session")
def standing_joints(go2_model):
    return standing_configuration(go2_model)[7:].copy()


@pytest.fixture(scope="session")
def standing_base_height(go2_model):
    return float(standing_configuration(go2_model)[2])


@pytest.fixture(scope="session")
def make_state(standing_joints, standing_base_height):
    """RobotState at t with the base at (x, y) over a surface at `ground`, standing joints."""
    def make(t, x, y=0.0, yaw=0.0, v=(0.0, 0.0, 0.0), ground=0.3, roll=0.0, pitch=0.0, joints=None, z=None):
        return RobotState(
            float(t),
            np.array([x, y, ground + standing_base_height if z is None else z]),
            rpy_to_quat((roll, pitch, yaw)),
            np.array(v, dtype=float), np.zeros(3),
            (standing_joints if joints is None else np.asarray(joints, dtype=float)).copy(), np.zeros(12))
    return make


def _disc_points(x, y, r, rings=(0.5, 1.0 - 1e-9), n=48):
    pts = [(x, y)]
    for f in rings:
        for k in range(n):
            a = 2 * math.pi * k / n
            pts.append((x + f * r * math.cos(a), y + f * r * math.sin(a)))
    return pts


@pytest.fixture(scope="session")
def foot_fits():
    """foot_fits(terrain, p, r): the whole foot disc of radius r around p's xy lies on one walkable
    top at p.z - r (sampled on the TerrainMap itself)."""
    def fits(terrain, p, r=FOOT_RADIUS):
        h = p[2] - r
        for x, y in _disc_points(p[0], p[1], r):
            s = terrain.surface_height(x, y)
            if s is None or abs(s - h) > 1e-9:
                return False
        return True
    return fits
