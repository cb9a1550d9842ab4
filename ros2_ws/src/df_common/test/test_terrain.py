from pathlib import Path

import pytest

from df_common.terrain import MapError, beam_map_data, load_map, parse_map

MAPS = Path(__file__).resolve().parents[4] / "maps"


@pytest.mark.parametrize("width", [0.10, 0.15, 0.20, 0.25, 0.30])
def test_shipped_beam_maps_have_the_named_width_and_a_non_walkable_floor(width):
    m = load_map(MAPS / f"beam_{width:.2f}.yaml")
    assert m.beam_width == pytest.approx(width, abs=1e-12)
    assert not m.floor_walkable
    (beam,) = m.beams()
    assert beam.length == pytest.approx(3.0)
    assert m.surface_height(1.5, 0.0) == pytest.approx(beam.top)
    assert m.surface_height(1.5, width / 2 + 0.01) is None  # beside the beam: a drop to the floor
    assert m.surface_height(m.start.x, m.start.y) == pytest.approx(beam.top)
    assert m.goal_x > beam.x_max


def test_flat_map_is_walkable_everywhere():
    m = load_map(MAPS / "flat.yaml")
    assert m.surface_height(12.0, -3.0) == 0.0


def test_unknown_map_file_is_a_clear_error(tmp_path):
    with pytest.raises(MapError, match="not found"):
        load_map(tmp_path / "nope.yaml")


def test_malformed_yaml_is_a_clear_error(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("format: df_map/1\nsurfaces: [ {x: [0, 1]\n")
    with pytest.raises(MapError, match="not valid YAML"):
        load_map(p)


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.update(format="other"), "format"),
    (lambda d: d["surfaces"][1].update(y=[0.075, -0.075]), "positive extent"),
    (lambda d: d["surfaces"][1].update(top=float("nan")), "finite"),
    (lambda d: d["surfaces"][1].update(kind="lava"), "kind"),
    (lambda d: d["surfaces"][1].update(top=-0.1), "above the floor"),
    (lambda d: d.pop("goal"), "goal"),
    (lambda d: d["start"].update(y=2.0), "not on a walkable surface"),
])
def test_invalid_map_contents_name_the_problem(mutate, message):
    d = beam_map_data(0.15)
    mutate(d)
    with pytest.raises(MapError, match=message):
        parse_map(d, "test.yaml")


def test_negative_beam_width_is_refused():
    with pytest.raises(MapError, match="positive"):
        beam_map_data(-0.15)
