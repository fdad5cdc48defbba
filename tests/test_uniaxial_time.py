"""A uniaxial strip in time (MODEL.md sections 7 and 9): lambda2 solves s2 = 0 at every instant, the branches'
stress along 2 and the charge included, so the branches' flow depends on the charge. ``cycles.in_time`` traces the
width along every leg (``kinematics.Traced``) and puts the traces right until s2 = 0 at every step.

The reference is an independent implementation (tests/uniaxial_time_reference.py, numpy and scipy alone: the
cycle as a differential-algebraic system, LSODA at rtol 1e-11 with lambda2 re-solved by brentq inside every
evaluation, the steady state by Newton's method on the whole cycle). It takes about 5 s a design, so its numbers
are kept here; ``python tests/uniaxial_time_reference.py`` prints them again.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from degcli.cli.main import app
from degcli.core.cycles.run import rate_shapes
from degcli.core.kinematics import Traced, Uniaxial
from degcli.core.limits import emi_boundary_sq
from degcli.design import Design

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "configs" / "vhb4910_viscoelastic.toml"

#: (lambda_m, phi_in [V], f [Hz], harvest [J], viscous [J], leakage [J], (lambda2 at a, b, c, d)): the
#: constant-charge cycle of the example film in uniaxial, from tests/uniaxial_time_reference.py
REFERENCE = [
    (2.75, 500.0, 0.05, 2.2556778662696786e-06, 0.00037254927786377855, 3.780656079193144e-07,
     (0.63270897341, 0.603187166941, 0.603256504726, 0.632783433225)),
    (3.0, 1000.0, 5.0, 2.3278569485279954e-05, 0.00012474001386580377, 1.782293269218993e-08,
     (0.633486916169, 0.578277226009, 0.578586984688, 0.633827932117)),
    (3.25, 2000.0, 0.2, 0.00014955704014507631, 0.002779191685709356, 2.135452765939086e-06,
     (0.637757472767, 0.558561616624, 0.559898216771, 0.639362488477)),
    (3.5, 3000.0, 1.0, 0.0005109682102775043, 0.001998019302593158, 1.1801613882990728e-06,
     (0.646048781273, 0.545368871253, 0.548839645405, 0.650209143723)),
    (4.0, 4000.0, 0.5, 0.0016552166771884314, 0.0066346337563009256, 5.938121309082315e-06,
     (0.667299901859, 0.524969077871, 0.532673095049, 0.677384951999)),
    (4.5, 5000.0, 2.0, 0.004739289712557895, 0.003183384419523527, 3.6859269503917314e-06,
     (0.713869650848, 0.52981518944, 0.547227558595, 0.737501157345)),
    (5.0, 4000.0, 0.1, 0.00344613826144069, 0.018628207158467053, 4.4483415026299597e-05,
     (0.691706086887, 0.480838895294, 0.490342226235, 0.707799742889)),
    (4.0, 1000.0, 1.0, 9.32588774475579e-05, 0.0038646136097157556, 1.3799550278590648e-07,
     (0.634318457448, 0.501391124831, 0.501800913145, 0.634847034848)),
]


def _batch(lam_m, phi, f, **more):
    design = Design.load(EXAMPLE).replace(loading="uniaxial")
    values = {"cycle.lambda_m": np.asarray(lam_m, float), "cycle.phi_in": np.asarray(phi, float),
              "cycle.timing.frequency": np.asarray(f, float)}
    values.update({f"cycle.{k}": np.asarray(v, float) for k, v in more.items()})
    return design.batch(np.size(lam_m), values)


def test_constant_charge_matches_the_independent_reference():
    lam_m, phi, f, harvest, viscous, leakage, widths = (np.array(x) for x in zip(*REFERENCE))
    membrane, spec = _batch(lam_m, phi, f)
    r = rate_shapes()["constant_charge"].run(membrane, spec)
    items = r.energy_items()
    # SDIRK4 at 160 steps a leg: the viscous dissipation of the slowest design is off by its step error, 1.6e-8
    assert np.max(np.abs(items["harvested"][1] / harvest - 1.0)) < 1e-7
    assert np.max(np.abs(r.viscous_J / viscous - 1.0)) < 1e-7
    assert np.max(np.abs(r.leakage_J / leakage - 1.0)) < 1e-7
    for k, state in enumerate(("a", "b", "c", "d")):
        assert np.max(np.abs(r.transverse_stretch(state) - widths[:, k])) < 1e-9, state
    assert np.all(r.steady_found) and np.all(r.width_residual <= 1e-10)


@pytest.mark.parametrize("shape", sorted(rate_shapes()))
def test_every_shape_holds_s2_at_zero_and_closes_its_balance(shape):
    """Designs that meet the output voltage on the way down (the seed's edge follows it) and designs that do not."""
    membrane, spec = _batch([3.5, 4.5, 5.0], [3000.0, 5000.0, 6000.0], [1.0, 2.0, 0.1], phi_out=[7000.0] * 3)
    r = rate_shapes()[shape].run(membrane, spec, steps=80)
    assert np.all(r.width_residual <= 1e-10), r.width_residual
    assert np.all(np.abs(r.balance_residual) < 1e-8), r.balance_residual
    G = np.max(membrane.material.shear_modulus())
    for state in r.states:  # each state's s2, the branches' stress along 2 included
        assert np.max(np.abs(r.transverse_stress_Pa(state.key))) < 1e-8 * G, state.key
    if shape == "seed":
        assert set(r.event.tolist()) == {-1, 2}  # relaxed to the bottom; met phi_out
        met = r.event == 2
        assert np.allclose(r.voltage_V("d_prime")[met], 7000.0, rtol=1e-9)


def test_with_no_charge_the_width_flows_as_the_thickness():
    """MODEL.md section 9: a uniaxial test with no charge keeps xi_i2 = xi_i3 (e1 + 2 e2 = 0 for each branch)."""
    membrane, spec = _batch([3.0, 4.0], [1e-3, 1e-3], [0.2, 2.0])
    r = rate_shapes()["constant_charge"].run(membrane, spec, steps=80)
    e = r.start_log_xi
    N = e.shape[1] // 2
    assert np.max(np.abs(e[:, :N] + 2.0 * e[:, N:])) < 1e-10


def test_a_strip_that_dissipates_nothing_is_the_elastic_one():
    membrane, spec = _batch([3.5, 4.0], [2000.0, 3000.0], [1.0, 1.0])
    branches = replace(membrane.branches, shear_moduli_Pa=np.zeros_like(membrane.branches.shear_moduli_Pa))
    elastic = replace(membrane, branches=branches, leakage=None)
    r = rate_shapes()["seed"].run(elastic, spec, steps=40)
    e = rate_shapes()["seed"].elastic_form.run(elastic, spec)
    assert np.allclose(r.energy_items()["harvested"][1], e.energy_items()["harvested"][1], rtol=1e-12)
    assert np.allclose(r.transverse_stretch("c"), e.transverse_stretch("c"), rtol=1e-12)


def test_a_traced_width_interpolates_to_fourth_order():
    """kinematics.Traced: exact on a cubic (its fourth-order slopes are), pieces meeting at a kink, a line beyond."""
    x = np.linspace(2.0, 4.0, 41)[:, None] * np.ones(2)
    cubic = lambda t: 0.7 - 0.1 * t + 0.02 * t**2 - 0.003 * t**3  # noqa: E731
    t = np.random.default_rng(1).uniform(2.0, 4.0, (13, 2))
    l2, d2, dd2 = Traced.of([(x[::-1], cubic(x[::-1]))]).transverse(t)
    assert np.allclose(l2, cubic(t), rtol=0, atol=1e-14)
    assert np.allclose(d2, -0.1 + 0.04 * t - 0.009 * t**2, rtol=0, atol=1e-12)
    assert np.allclose(dd2, 0.04 - 0.018 * t, rtol=0, atol=1e-10)
    lo, hi = np.linspace(2.0, 3.0, 21)[:, None] * np.ones(2), np.linspace(3.0, 4.0, 21)[:, None] * np.ones(2)
    kink = lambda t: np.where(t < 3.0, cubic(t), cubic(t) + 0.05 * (t - 3.0))  # noqa: E731
    two = Traced.of([(lo, kink(lo)), (hi, kink(hi))])
    assert np.allclose(two.transverse(t)[0], kink(t), rtol=0, atol=1e-14)
    beyond = np.array([[1.9, 1.9], [4.2, 4.2]])
    slope_lo, slope_hi = -0.1 + 0.04 * 2 - 0.009 * 4, -0.1 + 0.04 * 4 - 0.009 * 16
    assert np.allclose(Traced.of([(x, cubic(x))]).transverse(beyond)[0][:, 0],
                       [cubic(2.0) - 0.1 * slope_lo, cubic(4.0) + 0.2 * slope_hi], rtol=0, atol=1e-12)


@pytest.mark.parametrize("force", [False, True])
def test_a_traced_width_is_unstable_where_its_hessian_is(force):
    """The instability of a traced width: at D_EMI the Hessian of F over (lambda2, D), and lambda1 under force
    control, is singular (central differences of F alone, in the variables scaled by their values), and it is
    positive definite below it."""
    membrane = _batch([4.0], [1000.0], [1.0])[0].elastic()
    eps = float(np.ravel(membrane.permittivity_F_per_m)[0])
    l1 = np.array([2.0, 3.0, 4.5])
    l2 = l1**-0.5 * np.array([1.02, 1.1, 1.3])  # (one state per design: lambda2 traced flat at it)
    traced = replace(membrane, loading=Traced.of([(np.linspace(1.5, 5.0, 9)[:, None] * np.ones(3),
                                                   np.ones((9, 1)) * l2)]))
    D2 = emi_boundary_sq(traced, l1, np.full(3, force))

    def F(x1, x2, D):
        w = float(np.ravel(membrane.material.planar(np.array([x1]), np.array([x2]), 0, True)[0])[0])
        return w + D**2 / (2 * eps * x1**2 * x2**2)

    names = ([0] if force else []) + [1, 2]
    for j in range(3):

        def hessian(D):
            x0 = np.array([l1[j], l2[j], D])
            h = 1e-4 * x0
            M = np.empty((len(names), len(names)))
            for a, p in enumerate(names):
                for b, q in enumerate(names):
                    ep, eq = np.eye(3)[p] * h[p], np.eye(3)[q] * h[q]
                    M[a, b] = ((F(*(x0 + ep + eq)) - F(*(x0 + ep - eq)) - F(*(x0 - ep + eq)) + F(*(x0 - ep - eq)))
                               / (4 * h[p] * h[q]) * x0[p] * x0[q])
            return M

        M = hessian(np.sqrt(D2[j]))
        assert abs(np.min(np.linalg.eigvalsh(M))) < 1e-5 * np.max(np.abs(M)), j
        assert np.min(np.linalg.eigvalsh(hessian(0.9 * np.sqrt(D2[j])))) > 0, j


def test_the_command_line_runs_a_uniaxial_strip_in_time(tmp_path):
    cfg = tmp_path / "uni_ve.toml"
    cfg.write_text(EXAMPLE.read_text().replace("[cycle]", '[cycle]\nloading = "uniaxial"', 1))
    r = CliRunner().invoke(app, ["cycle", "run", str(cfg), "--no-plot", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
    assert doc["loading"] == "uniaxial"
    for key, state in doc["states"].items():
        assert abs(state["transverse_stress_Pa"]) < 1e-3, key  # s2 = 0, the branches' stress included
    assert doc["states"]["a"]["transverse_stretch"] != pytest.approx(float(doc["states"]["a"]["stretch"]) ** -0.5,
                                                                      rel=1e-6)  # (the branches move the width)


def test_a_cosine_profile_is_refused_with_one_line(tmp_path):
    cfg = tmp_path / "uni_ve.toml"
    text = EXAMPLE.read_text().replace("[cycle]", '[cycle]\nloading = "uniaxial"', 1)
    cfg.write_text(text.replace('profile = "linear"', 'profile = "cosine"'))
    r = CliRunner().invoke(app, ["cycle", "run", str(cfg), "--no-plot"])
    assert r.exit_code == 1
    assert 'cycle.timing.profile: a uniaxial strip runs in time with profile = "linear" only' in r.output
    assert len(r.output.strip().splitlines()) == 1


def test_the_free_width_loading_is_the_uniaxial_one():
    assert Uniaxial.free_in_stability and Traced.free_in_stability and not Traced.free and not Traced.clamped


def test_an_edge_that_runs_out_of_charge_keeps_s2_at_zero():
    """The envelope from lambda_min = 1: the branches push the returning strip slack, the edge's charge reaches
    zero (its lowest curve falls below it), and the width there is the uncharged one of the state it returns to."""
    from degcli.core.verdict import verdict

    membrane, spec = _batch([4.0], [1000.0], [1.0], lambda_min=[1.0])
    r = rate_shapes()["envelope"].run(membrane, spec, steps=80)
    assert r.width_residual[0] <= 1e-10
    assert r.transverse_stretch("d")[0] == pytest.approx(r.transverse_stretch("a")[0], rel=1e-9)
    G = np.max(membrane.material.shear_modulus())
    assert all(abs(r.transverse_stress_Pa(s.key)[0]) < 1e-8 * G for s in r.states)
    assert [c.limit for c in verdict(r).violations(0)][:1] == ["tension"]


def test_a_charge_no_width_holds_fails_the_design():
    """A thin strip primed past the most its free width holds: the trace cannot settle, the design has no states
    (nan) and fails its stability, never "within all limits"."""
    from degcli.core.verdict import verdict

    membrane, spec = _batch([5.7], [1350.0], [1.0], lambda_min=[1.5])
    membrane = replace(membrane, L3_m=np.array([7e-5]))
    r = rate_shapes()["seed"].run(membrane, spec, steps=80)
    assert not r.steady_found[0] and np.isnan(r.displacement["c"][0])
    assert not verdict(r).within_limits[0]
    assert "instability" in [c.limit for c in verdict(r).violations(0)]
    # its peak voltage is not known (the last trace, which did not settle, is not the cycle's)
    values, legs, stretches = r.peaks()["voltage_V"]
    assert np.isnan(values[0]) and legs[0] == -1 and np.isnan(stretches[0])


def test_a_first_cycle_no_width_holds_has_no_states_either():
    membrane, spec = _batch([5.7], [1350.0], [1.0], lambda_min=[1.5])
    membrane = replace(membrane, L3_m=np.array([7e-5]))
    first = rate_shapes()["seed"].run(membrane, spec, steps=80).first_cycle
    assert not first.width_residual[0] <= 1e-6 and np.isnan(first.displacement["c"][0])
