"""Convergence against exact solutions (smaller versions of `lpjax verify` cases)."""
import numpy as np
import pytest

from lpjax import verify


@pytest.fixture(scope="module")
def sod():
    return verify.sod(ns=(100, 200, 400), variants=("pressure form",))  # the variant asserted on


def test_smooth_wave_second_and_first_order():
    r = verify.smooth_wave(ns=(32, 64, 128, 256))
    assert min(r["ratios"]) >= 3.5 and r["order"] >= 1.8
    assert 0.8 <= r["order_order1"] <= 1.3
    assert r["order_pressure_form"] >= 1.8


def test_unknown_sod_variant_is_refused():
    with pytest.raises(ValueError, match=r"unknown Sod variant\(s\) \['minmod'\]; valid: default, vanleer"):
        verify.sod(ns=(100,), variants=("minmod",))


def test_sod_converges_to_the_exact_solution(sod):
    r = sod
    assert r["order"] >= 0.8
    assert all(a > b for a, b in zip(r["errors"], r["errors"][1:]))
    assert r["plateau_worst_rel_error"] < 0.01
    assert r["overshoot_shock"] <= 0.05 and r["overshoot_contact"] <= 0.05
    # at or below the PyClaw (Roe, MC) errors at 400 cells, within 10%
    assert r["errors"][-1] < 1.1 * 1.13e-3


def test_published_pressure_form_misplaces_the_shock(sod):
    """The faithful scheme's post-shock density sits ~7% high at every resolution."""
    r = sod
    pf = r["variants"]["pressure form"]["plateau"]
    assert pf["rho4_rel_error"] > 0.05
    assert r["variants"]["default"]["plateau"]["rho4_rel_error"] < 0.01


def test_strong_rarefaction_and_strong_shock_stay_physical():
    for case in (verify.toro_123, verify.toro_strong):
        r = case(ns=(100, 200))
        assert r["min_P"] >= 0 and r["min_V"] > 0
        assert r["errors"][1] < r["errors"][0]


def test_expansion_into_vacuum():
    r = verify.vacuum_expansion(ns=(100, 200, 400))
    assert all(m == 0 for m in r["mass_rel_change"])
    assert all(abs(e) < 1e-10 for e in r["energy_rel_change"])
    e = np.abs(r["outer_particle_u_rel_error"])
    assert np.all(np.diff(e) < 0) and e[-1] < 0.06
    assert np.all(np.diff(r["front_speed_rel_error"]) < 0)


def test_two_material_water_air_shock_tube():
    """Stiffened gas (water) against ideal gas (air), each particle with its own EOS."""
    r = verify.two_material(ns=(100, 200, 400))
    assert r["passed"]
    assert r["order"] >= 0.8 and all(a > b for a, b in zip(r["errors"], r["errors"][1:]))
    # the material interface (a particle edge) within a third of a particle width of u* t
    assert max(r["interface_error_in_widths"]) < 0.35
    # no spurious pressure oscillation at the interface, and it falls with resolution
    assert max(r["pressure_dev_interface"]) < 1e-2 and r["pressure_dev_interface"][-1] < 2e-4
    assert all(a > b for a, b in zip(r["pressure_dev_interface"], r["pressure_dev_interface"][1:]))
    # star states of both materials within 1e-3 of the exact solution at n = 400
    assert max(abs(v) for v in r["plateau_rel_error"].values()) < 1e-3
    assert max(abs(e) for e in r["energy_rel_change"]) < 1e-12
