"""The terrain raster: elevation and foot traversability from the map's boxes."""

import math

import numpy as np
import pytest

from df_common.terrain import MapError, beam_map_data, load_map, parse_map
from df_planner.parameters import PlannerParameters
from df_planner.planner import FootstepPlanner
from df_planner.terrain_raster import TerrainRaster

R = 0.022


@pytest.mark.parametrize("resolution", [0.01, 0.005, 0.0025])
def test_a_beam_cell_is_traversable_exactly_when_the_foot_keeps_its_radius_from_both_edges(beam_map, resolution):
    raster = TerrainRaster(beam_map, resolution, R)
    iy, ix, _ = raster.cell_index(1.5, 0.0)
    column_y = raster.centres_y
    on_beam = np.abs(column_y) <= 0.075
    trav = raster.traversable[:, ix]
    assert np.all(np.abs(column_y[trav]) <= 0.075 - R + 1e-12)
    assert np.all(trav[on_beam & (np.abs(column_y) <= 0.075 - R - 1e-12)])
    assert np.all(raster.elevation[on_beam, ix] == 0.3)
    # Clearance on the beam is the distance to the nearer long edge, whatever the resolution.
    np.testing.assert_allclose(raster.clearance[on_beam, ix], 0.075 - np.abs(column_y[on_beam]), atol=1e-12)


def test_the_floor_of_a_beam_map_is_never_traversable(beam_map):
    raster = TerrainRaster(beam_map, 0.01, R)
    floor = raster.elevation == beam_map.floor_height
    assert floor.any()
    assert not raster.traversable[floor].any()
    assert not raster.walkable[floor].any()
    assert raster.foothold_margin(1.5, 0.3) < 0       # beside the beam, over the floor
    assert raster.clearance_at(1.5, 0.3) == -1.0


def test_the_platform_to_beam_junction_is_one_surface_but_its_corners_are_edges(beam_map):
    raster = TerrainRaster(beam_map, 0.01, R)
    # On the axis across the junction x = 0 there is no edge.
    assert raster.clearance_at(0.0, 0.0) == pytest.approx(0.075)
    assert raster.is_foothold(0.005, 0.0) and raster.is_foothold(-0.005, 0.0)
    # Beside the beam's start the platform ends at x = 0: a foot 1 cm behind it at y = 0.1 overhangs.
    assert raster.clearance_at(-0.01, 0.1) == pytest.approx(0.01)
    assert not raster.is_foothold(-0.01, 0.1)
    assert raster.clearance_at(-0.01, 0.07) == pytest.approx(math.hypot(0.01, 0.005))
    # The platform's own far edges.
    assert raster.clearance_at(-1.19, 0.0) == pytest.approx(0.01)
    assert raster.clearance_at(-0.6, 0.49) == pytest.approx(0.01)
    assert raster.is_foothold(-0.6, 0.5 - R) and not raster.is_foothold(-0.6, 0.5 - R + 1e-4)


def test_a_step_up_keeps_the_foot_its_radius_away_on_the_lower_surface_too():
    data = {"format": "df_map/1", "name": "step", "floor": {"height": 0.0, "walkable": True},
            "surfaces": [{"name": "step", "kind": "step", "x": [1.0, 2.0], "y": [-0.5, 0.5], "top": 0.1}],
            "start": {"x": 0.0, "y": 0.0, "yaw": 0.0}, "goal": {"x": 3.0}}
    raster = TerrainRaster(parse_map(data), 0.01, R)
    assert raster.clearance_at(0.99, 0.0) == pytest.approx(0.01)   # on the floor, 1 cm before the riser
    assert not raster.is_foothold(0.99, 0.0)
    assert raster.is_foothold(1.0 - R, 0.0) and raster.is_foothold(1.0 + R, 0.0)
    assert raster.surface_height_at(1.5, 0.0) == 0.1
    # The walkable floor outside the raster is traversable, far from every box.
    assert raster.is_foothold(50.0, 50.0)


def test_raster_clearance_agrees_with_the_exact_point_rule_at_every_cell_centre(gap_map):
    raster = TerrainRaster(gap_map, 0.01, R)
    rng = np.random.default_rng(3)
    ny, nx = raster.shape
    for _ in range(3000):
        i, j = int(rng.integers(ny)), int(rng.integers(nx))
        exact = raster.clearance_at(raster.centres_x[j], raster.centres_y[i])
        assert (exact >= R - 1e-12) == bool(raster.traversable[i, j])
        if raster.walkable[i, j]:
            assert exact == pytest.approx(raster.clearance[i, j], abs=1e-12)


def test_the_gap_and_a_foot_radius_either_side_of_it_are_not_traversable(gap_map):
    raster = TerrainRaster(gap_map, 0.01, R)
    for x in np.arange(1.2 - R + 0.001, 1.4 + R - 0.001, 0.005):
        assert not raster.is_foothold(float(x), 0.0), x
    assert raster.is_foothold(1.2 - R, 0.0) and raster.is_foothold(1.4 + R, 0.0)


def test_projection_lands_on_the_nearest_safe_point_within_reach(beam_map):
    raster = TerrainRaster(beam_map, 0.01, R)
    p, found = raster.project((1.0, 0.07), (1.0, 0.16), 0.21)
    assert found and p[1] == pytest.approx(0.075 - R, abs=2e-3) and p[1] <= 0.075 - R + 1e-9
    assert raster.is_foothold(*p)
    p, found = raster.project((1.0, 0.3), (1.0, 0.3), 0.1)           # nothing safe within 0.1 m
    assert not found


def test_occupancy_data_is_0_where_the_foot_fits_and_100_elsewhere(beam_map):
    raster = TerrainRaster(beam_map, 0.01, R)
    data = raster.occupancy_data()
    assert data.dtype == np.int8 and data.size == raster.shape[0] * raster.shape[1]
    np.testing.assert_array_equal(data.reshape(raster.shape) == 0, raster.traversable)
    assert set(np.unique(data).tolist()) == {0, 100}


def test_a_beam_narrower_than_the_foot_is_reported(go2_model):
    narrow = parse_map(beam_map_data(0.04), "beam_0.04")
    raster = TerrainRaster(narrow, 0.01, R)
    assert raster.untraversable_surfaces() == ["beam"]
    planner = FootstepPlanner(narrow, PlannerParameters(), go2_model)
    assert "no foothold fits on beam" in planner.map_notes


def test_malformed_or_missing_maps_are_refused_with_the_file_and_the_reason(tmp_path, go2_model):
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: df_map/1\nfloor: {height: 0.0, walkable: false}\nsurfaces:\n"
                   "- {name: beam, kind: beam, x: [0.0, 3.0], y: [0.075, -0.075], top: 0.3}\n"
                   "start: {x: 1.0, y: 0.0, yaw: 0.0}\ngoal: {x: 3.0}\n")
    with pytest.raises(MapError, match=r"bad\.yaml.*max > min"):
        FootstepPlanner.from_map_file(bad, PlannerParameters(), go2_model)
    broken = tmp_path / "broken.yaml"
    broken.write_text("format: df_map/1\nsurfaces: [\n")
    with pytest.raises(MapError, match="not valid YAML"):
        FootstepPlanner.from_map_file(broken, PlannerParameters(), go2_model)
    with pytest.raises(MapError, match="not found"):
        FootstepPlanner.from_map_file(tmp_path / "missing.yaml", PlannerParameters(), go2_model)
    with pytest.raises(MapError, match="TerrainMap"):
        TerrainRaster({"format": "df_map/1"}, 0.01, R)


@pytest.mark.parametrize("field, value", [("raster_resolution", 0.02), ("raster_resolution", 0.0),
                                          ("foot_radius", -0.01), ("raster_margin", 0.0)])
def test_raster_parameters_out_of_range_are_refused_naming_the_parameter(field, value):
    with pytest.raises(ValueError, match=field):
        PlannerParameters(**{field: value})


def test_shipped_maps_all_rasterize(maps_dir):
    for path in sorted(maps_dir.glob("*.yaml")):
        terrain = load_map(path)
        raster = TerrainRaster(terrain, 0.01, R)
        assert raster.traversable.any(), path
        if terrain.beams():
            width = terrain.beam_width
            iy, ix, _ = raster.cell_index(1.5, 0.0)
            ys = raster.centres_y[raster.traversable[:, ix]]
            assert ys.max() <= width / 2 - R + 1e-12 and ys.min() >= -width / 2 + R - 1e-12
