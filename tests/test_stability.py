"""Stability at the extremes (lpjax.stability, docs/stability.md): every run stays within
its stated error or stops with a diagnostic; none returns NaN.

The 1D cases run with LP order 2 at their quick resolution (a few seconds each); the
SPH baseline on the two cheap ones. The 2D cases here are the small ones (disordered
points, an isolated particle, collinear particles); Noh 2D, the vacuum disk and the
long Gresho run take minutes and are in ``lpjax stability`` and docs/stability.md.
"""
import pytest

from lpjax import stability
from lpjax.cli import main

CASES_1D = [n for n, c in stability.CASES.items() if c.dim == 1]


def _check(row, case):
    assert row["outcome"] != "nan", row
    assert row["outcome"] == case.expect, (row["outcome"], row["error"], row["bar"], row["diagnostic"])
    if row["outcome"] == "ok":
        assert row["error"] is None or row["error"] <= case.bar
        assert row["mass_rel_drift"] == 0.0  # particles carry fixed masses


@pytest.mark.parametrize("name", CASES_1D)
def test_lp_case_stays_within_its_bar_or_is_refused(name):
    case = stability.CASES[name]
    _check(stability.run_row(case, "lp2", quick=True), case)


@pytest.mark.parametrize("name", ["sod-cfl-1", "sod-10"])
def test_sph_at_cfl_one_and_with_ten_particles(name):
    case = stability.CASES[name]
    _check(stability.run_row(case, "sph", quick=True), case)


def test_refused_cfl_names_the_reason():
    row = stability.run_row("sod-cfl-1.5", "lp1")
    assert row["outcome"] == "refused" and "CFL must lie in (0, 1]" in row["diagnostic"]


def test_conservative_lp_keeps_energy_at_the_extremes():
    """Closed or periodic tubes: the conservative LP scheme's energy is exact to round-off
    even at a pressure ratio of 1e6, near vacuum and in strong compression."""
    for name in ("pressure-1e6", "toro-123", "noh-1d"):
        row = stability.run_row(name, "lp2", quick=True)
        assert abs(row["energy_rel_drift"]) < 1e-12, (name, row["energy_rel_drift"])


def test_uniform_flow_on_jittered_points_lp_within_its_bar_sph_not():
    """A lattice jittered by 20%, Voronoi volumes: LP keeps a uniform flow uniform within
    1% at t = 0.2 (the residual of its pair-area closure is the only force); SPH's
    summation density on the same points is noisy, and so are its pressure and flow,
    by more than ten times LP's error."""
    case = stability.CASES["jitter-20-2d"]
    lp = stability.run_row(case, "lp2")
    _check(lp, case)
    sph = stability.run_row(case, "sph")
    assert sph["outcome"] == "inaccurate" and sph["error"] > 10 * lp["error"], (sph, lp)


def test_uniform_flow_on_random_points():
    """A uniform flow on uniformly random points (Voronoi volumes): LP's pair areas do not
    close there, and until 2026-12-25 the uniform pressure acting on their residual gave
    27% spurious motion by t = 0.2 (a known defect, then an expected failure here). With
    the reference pressure that force is gone; what is left is the frame-dependent share
    of its work that now heats the gas (docs/method_nd.md, "The reference pressure"):
    measured 0.83% in P and 0.55% in u, within the 1% bar."""
    case = stability.CASES["random-2d"]
    row = stability.run_row(case, "lp2")
    assert row["outcome"] != "nan"
    assert row["error"] <= case.bar, row


# thirty periods, thousands of steps before the blow-up (2053 on 2026-12-25): its run, not its
# compile, is the cost. At LLVM level 0 the test took 433 s of the suite's 18 minutes, at level 2 100 s
@pytest.mark.usefixtures("llvm_optimised")
def test_central_gfd_blow_up_is_stopped_upwind_lp_is_within_its_bar():
    """The seminar's observation: without upwinding the accurate central GFD scheme blows
    up. The run stops itself with a NonPhysicalStateError naming step, time and
    particle; the LP upwind scheme on the same wave stays within its bar."""
    case = stability.CASES["central-2d"]
    row = stability.run_row(case, "lp2")
    _check(row, case)
    assert "at step" in row["diagnostic"] and "particle" in row["diagnostic"]
    _check(stability.run_row("acoustic-2d", "lp2"), stability.CASES["acoustic-2d"])


@pytest.mark.parametrize("name", ["isolated-2d", "collinear-2d"])
def test_degenerate_neighbourhoods_in_2d(name):
    case = stability.CASES[name]
    _check(stability.run_row(case, "lp2", quick=True), case)


def test_table_and_cli(tmp_path, capsys):
    rows = [stability.run_row("sod-cfl-1.5", m) for m in ("lp1", "sph")]
    paths = stability.write_outputs(rows, tmp_path)
    text = open(paths["md"]).read()
    assert text.count("**refused**") == 2 and "| sod-cfl-1.5 |" in text
    assert main(["stability", "no-such-case"]) == 2
    assert "unknown stability case(s) no-such-case" in capsys.readouterr().err
    assert main(["stability", "sod-cfl-1.5", "--output-dir", str(tmp_path / "cli")]) == 0
    assert (tmp_path / "cli" / "stability.json").exists()
