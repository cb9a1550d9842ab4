"""df_mpc_bench's output format (the figures themselves are measured, not asserted: docs/mpc.md)."""

import json

import pytest

from df_mpc.bench import main


def test_bench_prints_one_json_object_per_horizon_with_the_documented_keys(capsys):
    main(["--horizon", "10", "--json", "--iterations", "40"])
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1
    r = json.loads(lines[0])
    assert r["horizon"] == 10 and r["problems"] == 40
    for key in ("total_ms", "solve_ms"):
        assert set(r[key]) >= {"p50", "p95", "p99", "max"} and r[key]["p50"] > 0
    assert set(r["u0_error_N"]) >= {"p99", "max"}
    assert 0.0 <= r["active_fraction"] <= 1.0 and isinstance(r["fallbacks"], int)


def test_bench_set_takes_strings_and_lists_and_names_the_fields_on_a_bad_one():
    from df_mpc.bench import _parse_overrides

    weights = "state_weights=[" + ", ".join(["1"] * 12) + "]"
    out = _parse_overrides(["inertia_model=whole_robot", "f_min=4", weights])
    assert out == {"inertia_model": "whole_robot", "f_min": 4, "state_weights": (1,) * 12}
    with pytest.raises(SystemExit, match="NAME=VALUE with NAME one of"):
        _parse_overrides(["no_such_field=1"])
