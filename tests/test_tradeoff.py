"""Tests for the speed/accuracy trade study (lpjax.tradeoff, `lpjax tradeoff`)."""

import json

import numpy as np
import pytest

from lpjax import tradeoff
from lpjax.cli import main


def brute_front(t, e):
    """Indices not dominated by any other point (no worse in both, better in one)."""
    out = []
    for i in range(len(t)):
        if not (np.isfinite(t[i]) and np.isfinite(e[i])):
            continue
        dominated = any(np.isfinite(t[j]) and np.isfinite(e[j]) and t[j] <= t[i] and e[j] <= e[i]
                        and (t[j] < t[i] or e[j] < e[i]) for j in range(len(t)) if j != i)
        if not dominated:
            out.append(i)
    return sorted(out)


@pytest.mark.parametrize("seed", range(20))
def test_pareto_front_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 60))
    t = rng.lognormal(size=n)
    e = rng.lognormal(size=n)
    if seed % 2:  # ties in time, in error and whole duplicated points
        t, e = np.round(t, 1), np.round(e, 1)
    if seed % 5 == 0:
        e[rng.integers(0, n)] = np.nan
    front = tradeoff.pareto_front(t, e)
    assert sorted(front.tolist()) == brute_front(t, e)
    assert np.all(np.diff(t[front]) >= 0)  # sorted by time
    assert np.all(np.diff(e[front]) <= 0)  # error falls along the front


def test_pareto_front_shape_mismatch():
    with pytest.raises(ValueError, match="shape"):
        tradeoff.pareto_front([1, 2], [1])


def _row(method, n, err, wall, status="ok"):
    return {"method": method, "n": n, "particles": n, "cfl": 0.5, "precision": "float64", "options": {},
            "error": err, "wall_s": wall, "wall_first_s": wall + 1, "steps": 10, "status": status}


def test_table_picks_cheapest_setting_reaching_target():
    rows = [_row("A", 100, 1e-2, 1.0), _row("A", 200, 4e-3, 2.0), _row("A", 400, 1e-3, 4.0),
            _row("A", 300, 9e-3, 0.5),  # cheaper than n=100 and also below 1e-2
            _row("B", 100, 5e-2, 0.1), _row("B", 800, 2e-3, 3.0),
            _row("B", 50, 1e-9, 0.01, status="failed: NonFiniteStateError")]
    tab = tradeoff.cheapest_table(rows, [1e-2, 5e-3, 1e-3, 1e-4])
    assert tab[1e-2]["A"]["n"] == 300
    assert tab[1e-2]["B"]["n"] == 800  # the failed row never counts
    assert tab[5e-3]["A"]["n"] == 200 and tab[5e-3]["B"]["n"] == 800
    assert tab[1e-3]["A"]["n"] == 400 and "B" not in tab[1e-3]
    assert tab[1e-4] == {}
    md = tradeoff.markdown_table(rows, [1e-2, 1e-4])
    assert md.count("\n| 1e-04 | — | — |") == 1
    assert "Failed settings: B" in md


def test_default_targets_span_the_errors():
    rows = [_row("A", 1, 2e-4, 1), _row("A", 2, 0.05, 1)]
    tg = tradeoff.default_targets(rows)
    assert tg == sorted(tg, reverse=True)
    assert min(tg) >= 2e-4 and max(tg) <= 0.05 and 1e-3 in tg and 1e-2 in tg


def test_unknown_case_and_method():
    with pytest.raises(ValueError, match="unknown trade-study case 'nope'.*smooth-wave"):
        tradeoff.get_case("nope")
    with pytest.raises(ValueError, match="unknown trade-study case"):
        tradeoff.run_study("nope")
    with pytest.raises(ValueError, match="unknown method"):
        tradeoff.setting("fvm", 10)
    with pytest.raises(ValueError, match="precision"):
        tradeoff.setting("lp2", 10, precision="float16")


def test_cli_unknown_case_exits_2(capsys):
    rc = main(["tradeoff", "nope", "--quick"])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("lpjax: error: unknown trade-study case 'nope'")


def test_every_case_has_quick_settings():
    for name, case in tradeoff.CASES.items():
        q, f = case.quick(), case.full()
        assert q and f and len(f) >= len(q), name
        assert {s["solver"] for s in q} >= {"lp1", "lp2"}, name
        assert any(s["solver"] == "sph" for s in q), name


def test_failed_setting_is_recorded_not_raised():
    # a CFL above 1 is refused: the row says so, and the study goes on
    row = tradeoff.run_setting("smooth-wave", tradeoff.setting("lp2", 16, cfl=1.5), quick=True)
    assert row["status"].startswith("failed: ValueError") and "CFL" in row["status"] and np.isnan(row["error"])


def test_smoke_study_two_settings(tmp_path):
    settings = [tradeoff.setting("lp1", 32, cfl=0.5), tradeoff.setting("lp2", 32, cfl=0.5)]
    study = tradeoff.run_study("smooth-wave", settings=settings)
    rows = study["rows"]
    assert [r["method"] for r in rows] == ["LP order 1", "LP order 2"]
    for r in rows:
        assert r["status"] == "ok" and np.isfinite(r["error"]) and r["error"] > 0
        assert r["wall_s"] > 0 and r["wall_first_s"] > 0 and r["compile_s"] >= 0
        assert r["particles"] == 32 and r["steps"] > 0
    assert rows[1]["error"] < rows[0]["error"] / 3  # second order beats first at equal n
    paths = tradeoff.write_outputs(study, tmp_path)
    data = json.loads(open(paths["json"]).read())
    assert len(data["rows"]) == 2 and data["case"] == "smooth-wave"
    assert open(paths["png"], "rb").read(8) == b"\x89PNG\r\n\x1a\n"
    assert "LP order 2" in open(paths["md"]).read()
