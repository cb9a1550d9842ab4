"""Parameters are validated with errors naming the parameter, config/df_sim.yaml mirrors the
defaults, and bad terrain files give clear errors, never a half-built world."""

from dataclasses import fields, is_dataclass
from pathlib import Path

import pytest
import yaml

from df_common.terrain import MapError, beam_map_data, load_map, parse_map
from df_sim.params import SimNodeParameters, SimParameters
from df_sim.simulation import Go2Simulation

CONFIG = Path(__file__).resolve().parents[1] / "config" / "df_sim.yaml"


def _as_yaml(params):
    """A parameters dataclass as its ROS parameter file holds it: nested groups, lists for tuples."""
    return {f.name: _as_yaml(v) if is_dataclass(v) else list(v) if isinstance(v, tuple) else v
            for f in fields(params) for v in [getattr(params, f.name)]}


def test_config_yaml_mirrors_the_parameter_defaults():
    values = yaml.safe_load(CONFIG.read_text())["sim_node"]["ros__parameters"]
    defaults = {**_as_yaml(SimNodeParameters()), **_as_yaml(SimParameters())}
    assert values == defaults


def test_the_simulated_go2_takes_the_one_dds_parameters_type_of_the_link():
    from df_go2.dds import DdsParameters

    assert SimNodeParameters().dds == DdsParameters()
    with pytest.raises(ValueError, match="peer"):
        SimNodeParameters(interface="unitree_dds", dds=DdsParameters(peers=("robot.local",)))


def test_unitree_dds_interface_runs_in_lockstep_and_unknown_interfaces_are_refused():
    assert SimNodeParameters(interface="unitree_dds").dds.domain_id == 1
    assert SimNodeParameters(interface="unitree_dds", synchronous=True).synchronous   # lockstep over the Go2 link
    with pytest.raises(ValueError, match="interface must be one of"):
        SimNodeParameters(interface="dds")


def test_a_slowed_robot_on_unitree_dds_needs_its_clock_published():
    assert SimNodeParameters(interface="unitree_dds", publish_clock=True, realtime_factor=0.5).realtime_factor == 0.5
    assert SimNodeParameters(interface="ros", realtime_factor=0.5).realtime_factor == 0.5   # ros has /clock anyway
    with pytest.raises(ValueError, match="needs publish_clock true"):
        SimNodeParameters(realtime_factor=0.5)              # unitree_dds, the default
    with pytest.raises(ValueError, match="realtime_factor"):
        SimNodeParameters(realtime_factor=0.0)
    with pytest.raises(ValueError, match="publish_clock must be true or false"):
        SimNodeParameters(interface="unitree_dds", publish_clock="yes")


@pytest.mark.parametrize("kwargs, words", [
    ({"timestep": 0.0}, "timestep"),
    ({"control_dt": 0.0025}, "whole multiple"),
    ({"friction": -1.0}, "friction"),
    ({"foot_radius": float("nan")}, "foot_radius must be a finite number"),
    ({"integrator": "verlet"}, "integrator"),
    ({"seed": -3}, "seed"),
    ({"latency_ticks": 1.5}, "latency_ticks"),
    ({"push_duration_min": 0.5, "push_duration_max": 0.4}, "push_duration_max"),
    ({"contact_timeconst": 0.001}, "contact_timeconst"),
])
def test_bad_simulation_parameters_raise_naming_the_parameter(kwargs, words):
    with pytest.raises(ValueError, match=words):
        SimParameters(**kwargs)


def test_bad_node_parameters_raise_naming_the_parameter():
    with pytest.raises(ValueError, match="record_video"):
        SimNodeParameters(record_video="trial.avi")
    with pytest.raises(ValueError, match="sync_timeout"):
        SimNodeParameters(sync_timeout=0.0)


def test_an_unknown_map_file_is_a_clear_error(tmp_path):
    with pytest.raises(MapError, match="map file not found"):
        load_map(tmp_path / "no_such_map.yaml")


def test_a_negative_beam_width_is_a_clear_error(tmp_path):
    with pytest.raises(MapError, match="beam width must be positive"):
        beam_map_data(-0.15)
    data = beam_map_data(0.15)
    data["surfaces"][1]["y"] = [0.075, -0.075]
    path = tmp_path / "negative_beam.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(MapError, match="positive extent"):
        load_map(path)


def test_a_map_whose_start_leaves_a_foot_in_the_air_is_refused():
    data = beam_map_data(0.15)
    data["start"] = {"x": 1.5, "y": 0.0, "yaw": 0.0}       # on the 0.15 m beam: the feet are wider
    with pytest.raises(ValueError, match="off every walkable surface"):
        Go2Simulation(parse_map(data), SimParameters())


def test_every_shipped_map_builds_a_world_with_the_robot_on_its_feet():
    maps = sorted((Path(__file__).resolve().parents[4] / "maps").glob("*.yaml"))
    assert maps
    for path in maps:
        terrain = load_map(path)
        sim = Go2Simulation(terrain, SimParameters())
        world_geoms = [sim.model.geom(g).name for g in range(sim.model.ngeom) if sim.model.geom_bodyid[g] == 0]
        assert len(world_geoms) == 1 + len(terrain.boxes) and world_geoms[0] == "floor"
        for box in terrain.boxes:                       # each box spans floor to top
            g = sim.model.geom(world_geoms[1 + terrain.boxes.index(box)])
            assert g.pos[2] + g.size[2] == pytest.approx(box.top) and g.pos[2] - g.size[2] == pytest.approx(
                terrain.floor_height)
        assert sim.true_state().is_finite() and not sim.fall_status().fallen
