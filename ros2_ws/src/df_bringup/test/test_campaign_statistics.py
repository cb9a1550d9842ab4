"""Campaign statistics: Wilson intervals and Fisher's exact test against known values, and a
campaign's results written from rows: rates out of crossed-or-fell, faults named at the top and
the command's exit code 1, the commit in every file."""


import pytest

from df_bringup.campaign import write_results
from df_bringup.success_statistics import fisher_exact, format_rate, wilson_interval


def test_wilson_interval_matches_the_closed_form_at_the_papers_counts():
    assert wilson_interval(4, 5) == pytest.approx((0.3755, 0.9638), abs=1e-4)
    assert wilson_interval(5, 5) == pytest.approx((0.5655, 1.0), abs=1e-4)
    assert wilson_interval(0, 20) == pytest.approx((0.0, 0.1611), abs=1e-4)
    assert format_rate(1, 5) == "1/5 [0.04, 0.62]"


def test_wilson_interval_holds_the_rate_at_every_count():
    """Exactly, also at 0 and n of n, where the closed form's end is the rate up to a rounding error
    (the 20-per-cell table's plot refused 10/10's as a negative error bar)."""
    for n in range(1, 61):
        for k in range(n + 1):
            lo, hi = wilson_interval(k, n)
            assert 0.0 <= lo <= k / n <= hi <= 1.0, (k, n, lo, hi)
    assert wilson_interval(0, 3)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0


def test_fisher_exact_of_one_against_five_of_five_is_the_hypergeometric_tail():
    # P = 2 * C(6,1) C(4,4) / C(10,5) ... both tails of the 1-vs-5 table: 12/252
    assert fisher_exact(1, 5, 5, 5) == pytest.approx(12 / 252)
    assert fisher_exact(4, 5, 5, 5) == pytest.approx(1.0)


def _row(gait, d, v, seed, outcome, reason=""):
    return {"gait": gait, "duty_factor": d, "speed": v, "seed": seed, "beam_width": 0.15, "outcome": outcome,
            "success": outcome == "crossed", "reason": reason, "distance_m": 3.0,
            "code_version": {"describe": "abc1234", "commit": "a" * 40, "dirty": False}}


def test_a_campaign_with_a_fault_says_so_first_leaves_it_out_of_the_rate_and_exits_1(tmp_path):
    rows = [_row("trot", 0.5, 0.4, s, "fell", "roll 0.61 rad > 0.60 at t = 7.000 s") for s in range(3)]
    rows += [_row("trot", 0.5, 0.4, 3, "crossed"),
             _row("trot", 0.5, 0.4, 4, "fault", "mpc_node node died at t = 2.000 s: exited with code -9")]
    rows += [_row("trot", 0.75, 0.4, s, "crossed") for s in range(5)]
    rc = write_results("paper", "paper", tmp_path, rows, "df_campaign paper", 60.0, 0.0)
    md = (tmp_path / "paper.md").read_text()
    assert rc == 1
    head = md.split("| gait |")[0]
    assert "1 of 10 trials ended in a fault" in head and "mpc_node node died" in head
    assert f"Commit: {'a' * 40}" in head
    assert "| trot | 0.5 | 0.4 | 1/4 [0.05, 0.70] | 1 | 4/5 [0.38, 0.96] |" in md
    assert "| 0.4 | trot 0.5 vs trot 0.75 | 1/4 vs 5/5 |" in md
    assert (tmp_path / "paper_success.png").stat().st_size > 10_000


def test_a_campaign_without_faults_exits_0(tmp_path):
    rows = [_row("walk", 0.75, 0.3, s, "crossed") for s in range(3)]
    assert write_results("sweep", "sweep", tmp_path, rows, "df_campaign sweep", 10.0, 15.0) == 0
    md = (tmp_path / "sweep.md").read_text()
    assert "ended in a fault" not in md and "3/3 [0.44, 1.00]" in md


def test_the_sweep_reports_the_duty_factor_effect_per_width_with_fishers_test(tmp_path):
    rows = []
    for w, ok_low, ok_high in ((0.10, 0, 1), (0.15, 1, 5)):
        for g, d, ok in (("trot", 0.5, ok_low), ("walk", 0.75, ok_high)):
            rows += [dict(_row(g, d, 0.3, s, "crossed" if s < ok else "fell", "roll 0.61 rad > 0.60 at t = 7.000 s"),
                          beam_width=w) for s in range(5)]
    assert write_results("sweep", "sweep", tmp_path, rows, "df_campaign sweep", 10.0, 25.0) == 0
    md = (tmp_path / "sweep.md").read_text()
    assert "| walk | 0.75 | 1/5 [0.04, 0.62] | 5/5 [0.57, 1.00] |" in md
    assert "| beam | walk 0.75 vs trot 0.5 |" in md
    assert "| 0.10 m | +20 pts, p = 1 |" in md
    assert f"| 0.15 m | +80 pts, p = {12 / 252:.2g} |" in md
