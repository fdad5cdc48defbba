"""The uniaxial strip (MODEL.md section 9): a free width, lambda2 from s2 = 0 at every state. Each check is
against something computed afresh: scipy's brentq for lambda2, finite differences of F, quadrature of the
allowable region, the voltage's maximum at a fixed stretch, and the cycle closed forms of the mode."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq, minimize_scalar

from degcli.core.cycles import CycleSpec, run_cycle
from degcli.core.envelope import envelope_energy_J
from degcli.core.kinematics import Uniaxial
from degcli.core import limits

from conftest import MODEL_PARAMS, make_membrane, write_seed_config

UNIAXIAL = Uniaxial()


def _membrane(model="ogden", n=1):
    name, params = MODEL_PARAMS[model]
    return replace(make_membrane(name, params, n=n), loading=UNIAXIAL)


def _l2_brentq(m, l1, D):
    """lambda2 with s2 = 0, by brentq on W_2 - D^2 / (eps l1^2 l2^3) from the uncharged l1^-1/2 up."""
    eps = float(m.permittivity_F_per_m[0])

    def s2(l2):
        return float(m.material.take([0]).planar(np.array([l1]), np.array([l2]), 1)[2][0]) - D**2 / (eps * l1**2 * l2**3)

    lo = l1**-0.5
    if D == 0:
        return lo
    hi = lo * 1.5
    while s2(hi) < 0:
        hi *= 1.5
    return brentq(s2, lo, hi, xtol=1e-15, rtol=1e-15)


def _F(m, l1, l2, D):
    return m.material.planar(l1, l2)[0] + D**2 / (2 * m.permittivity_F_per_m[0] * (l1 * l2) ** 2)


@pytest.mark.parametrize("model", MODEL_PARAMS)
def test_the_width_solves_s2_zero_and_the_stresses_are_derivatives_of_F(model):
    m = _membrane(model)
    rng = np.random.default_rng(3)
    l1 = rng.uniform(1.05, 3.5, 20)
    D = rng.uniform(0.0, 4e-4, 20)
    l2 = m.transverse_stretch(l1, D)
    ref = np.array([_l2_brentq(m, a, b) for a, b in zip(l1, D)])
    assert np.allclose(l2, ref, rtol=1e-12, atol=0)
    scale = np.abs(m.material.planar(l1, l2)[1]) + 1.0
    assert np.all(np.abs(m.transverse_stress(l1, D)) < 1e-10 * scale)  # s2 = 0 to 1e-10 of the stress scale
    h = 1e-6
    s1_fd = (_F(m, l1 * (1 + h), l2, D) - _F(m, l1 * (1 - h), l2, D)) / (2 * h * l1)
    assert np.all(np.abs(m.nominal_stress(l1, D) - s1_fd) < 1e-6 * scale)
    # the reduced F(l1, D) (lambda2 at s2 = 0): its derivatives are s1 (no work along 2) and phi / L3
    F = m.free_energy_density
    g_fd = (F(l1 * (1 + h), D) - F(l1 * (1 - h), D)) / (2 * h * l1)
    assert np.all(np.abs(m.work_stress(l1, D) - g_fd) < 1e-6 * scale)
    dD = 1e-8
    e_fd = (F(l1, D + dD) - F(l1, D - dD)) / (2 * dD)
    assert np.allclose(m.nominal_field(l1, D), e_fd, rtol=1e-6, atol=0)


def test_uncharged_the_width_is_the_inverse_root_and_the_capacitance_grows_as_lambda1():
    m = _membrane()
    lam = np.linspace(1.0, 5.0, 9)
    assert np.allclose(m.transverse_stretch(lam, 0.0), lam**-0.5, rtol=1e-15, atol=0)
    c0 = m.permittivity_F_per_m * m.area_m2 / m.L3_m
    assert np.allclose(m.capacitance(lam, 0.0) / c0, lam, rtol=1e-14, atol=0)
    # charging widens the strip: lambda2 rises with D, and with it the capacitance
    D = np.linspace(0.0, 3e-4, 7)
    l2 = m.transverse_stretch(3.0, D)
    assert np.all(np.diff(l2) > 0)


def test_a_quantity_of_a_free_width_asked_without_the_charge_is_an_error():
    from degcli.core.kinematics import NeedsCharge

    m = _membrane()
    with pytest.raises(NeedsCharge):
        m.areal_stretch(2.0)
    with pytest.raises(NeedsCharge):
        m.capacitance(2.0)


@pytest.mark.parametrize("model", ["ogden", "neo_hookean", "gent", "mooney_rivlin"])
@pytest.mark.parametrize("shape", ["seed", "constant_charge", "constant_voltage", "constant_field", "envelope"])
def test_every_shape_closes_its_balance_and_keeps_s2_zero(shape, model):
    n = 10
    rng = np.random.default_rng(11)
    m = _membrane(model, n)
    spec = CycleSpec(lambda_m=rng.uniform(2.0, 5.0, n), phi_in_V=rng.uniform(200.0, 3000.0, n),
                     lambda_min=rng.uniform(1.0, 1.6, n), phi_out_V=np.where(rng.random(n) < 0.3, 8000.0, np.nan),
                     force_control=rng.random(n) < 0.5)
    r = run_cycle(m, spec, shape)
    ok = np.isfinite(r.harvested_J)
    assert ok.sum() >= n // 2
    assert np.all(np.abs(r.balance_residual[ok]) < 1e-9)
    for leg in r.legs:  # each leg's work is the change of F, lambda2 re-solved at its ends
        e = leg.end_displacement * np.ones(n)
        s = leg.start_displacement * np.ones(n)
        dF = m.volume_m3 * (m.free_energy_density(leg.end_stretch, e) - m.free_energy_density(leg.start_stretch, s))
        total = leg.mechanical_work_J + leg.electrical_work_J
        scale = np.max(np.abs(r.legs[0].mechanical_work_J))
        assert np.allclose(total[ok], dF[ok], rtol=1e-9, atol=1e-12 * scale)
    for st in r.states:  # s2 = 0 at every state
        s2 = r.transverse_stress_Pa(st.key)[ok]
        assert np.all(np.abs(s2) < 1e-10 * (np.abs(r.nominal_stress_Pa(st.key)[ok]) + 1e3))


def test_textbook_shapes_meet_the_forms_of_a_free_width():
    """Constant charge: the open circuit's change of F less the uncharged film's; constant voltage: phi dQ
    and F; constant true field: eps E^2 V0 ln(a_m / a_min) (D / a = eps E along both field legs)."""
    m = _membrane()
    lo, hi, phi = 1.2, 4.0, 1500.0
    spec = CycleSpec(lambda_m=hi, phi_in_V=phi, lambda_min=lo)
    V0, eps = m.volume_m3[0], m.permittivity_F_per_m[0]

    def D_at_voltage(l1):  # phi = L3 D / (eps l1^2 l2^2) with l2 from s2 = 0, by brentq in D
        return brentq(lambda D: m.voltage(l1, D)[0] - phi, 1e-12, 1e-3, xtol=1e-18, rtol=1e-15)

    def F(l1, D):
        return _F(m, l1, _l2_brentq(m, l1, D), D)

    Dq = D_at_voltage(hi)
    expected_q = V0 * ((F(hi, 0) - F(lo, 0)) - (F(hi, Dq) - F(lo, Dq)))
    assert run_cycle(m, spec, "constant_charge").harvested_J[0] == pytest.approx(expected_q, rel=1e-9)
    D_lo = D_at_voltage(lo)
    # at a fixed voltage the electrical work out is phi (Q_m - Q_min); the cycle's net is that less what
    # charging and discharging at the two stretches take and give
    Q_out = m.charge(Dq)[0] - m.charge(D_lo)[0]
    r = run_cycle(m, spec, "constant_voltage")
    charge_in = V0 * (F(hi, Dq) - F(hi, 0.0))
    discharge = V0 * (F(lo, D_lo) - F(lo, 0.0))
    assert r.harvested_J[0] == pytest.approx(phi * Q_out - charge_in + discharge, rel=1e-9)
    E = m.true_field(hi, Dq)[0]
    a_hi = hi * _l2_brentq(m, hi, Dq)
    D_lo_E = brentq(lambda D: m.true_field(lo, D)[0] - E, 1e-12, 1e-3, xtol=1e-18, rtol=1e-15)
    a_lo = lo * _l2_brentq(m, lo, D_lo_E)
    r = run_cycle(m, spec, "constant_field")
    field_out = eps * E**2 * V0 * np.log(a_hi / a_lo)
    charge_in = V0 * (F(hi, Dq) - F(hi, 0.0))
    discharge = V0 * (F(lo, D_lo_E) - F(lo, 0.0))
    assert r.harvested_J[0] == pytest.approx(field_out - charge_in + discharge, rel=1e-9)


def test_the_stretch_controlled_instability_is_the_voltage_maximum_at_a_fixed_stretch():
    """Under a battery, a free width runs away where the voltage stops rising with the charge: D_EMI is the
    maximum of phi(D) at fixed lambda1 (the Hessian over lambda2 and D, reduced)."""
    m = _membrane()
    for l1 in (2.0, 3.5, 5.0):
        d_emi = np.sqrt(limits.emi_boundary_sq(m, np.array([l1]), force=False))[0]
        best = minimize_scalar(lambda D: -m.voltage(l1, D)[0], bounds=(0.2 * d_emi, 3 * d_emi), method="bounded",
                               options={"xatol": 1e-14 * d_emi})
        assert best.x == pytest.approx(d_emi, rel=1e-5)
    # a neo-Hookean strip never runs away at a fixed stretch (W_22 - W_2 / l2 = 4 mu / (l1^2 l2^4) > 0)
    nh = _membrane("neo_hookean")
    assert np.all(np.isinf(limits.emi_boundary_sq(nh, np.linspace(1.1, 5, 5), force=False)))


def test_the_force_controlled_instability_is_the_hessian_over_three_variables():
    m = _membrane()
    eps = m.permittivity_F_per_m[0]
    for l1 in (1.5, 2.5, 4.0):
        d2 = limits.emi_boundary_sq(m, np.array([l1]), force=True)[0]

        def smallest_eigenvalue(D):
            l2 = float(m.transverse_stretch(l1, D)[0])
            w = [float(x[0]) for x in m.material.planar(np.array([l1]), np.array([l2]))]
            X = D**2 / (eps * l1**2 * l2**2)
            f1D, f2D = -2 * D / (eps * l1**3 * l2**2), -2 * D / (eps * l1**2 * l2**3)
            H = np.array([[w[3] + 3 * X / l1**2, w[4] + 2 * X / (l1 * l2), f1D],
                          [w[4] + 2 * X / (l1 * l2), w[5] + 3 * X / l2**2, f2D],
                          [f1D, f2D, 1 / (eps * (l1 * l2) ** 2)]])
            s = np.sqrt(np.diag(H))
            return np.linalg.eigvalsh(H / np.outer(s, s))[0]

        D = np.sqrt(d2)
        assert smallest_eigenvalue(D * (1 - 1e-4)) > 0 > smallest_eigenvalue(D * (1 + 1e-4))
        assert d2 <= limits.emi_boundary_sq(m, np.array([l1]), force=False)[0]  # one more free variable


def _ogden(l1, l2, mu=29.54e3, a=1.615):
    """W_1, W_2, W_11, W_12, W_22 of the seed's one-term Ogden film, scalar (written out here)."""
    l3 = 1.0 / (l1 * l2)
    w1 = mu * (l1**a - l3**a) / l1
    w2 = mu * (l2**a - l3**a) / l2
    w11 = mu * ((a - 1) * l1**a + (a + 1) * l3**a) / l1**2
    w22 = mu * ((a - 1) * l2**a + (a + 1) * l3**a) / l2**2
    w12 = mu * a * l3**a / (l1 * l2)
    return w1, w2, w11, w12, w22


def _edge_sq_brute(m, spec, x, force):
    """D_up^2 at stretch x from each limit's own condition on s2 = 0, solved afresh in lambda2 with brentq:
    s1 = s_min, E = E_B(sqrt(l1 l2)) / S, and the Hessian over the free variables (lambda2, D; lambda1 too
    under force control) positive definite."""
    eps = float(m.permittivity_F_per_m[0])
    coef = np.asarray(m.breakdown.coefficients_V_per_m, float).reshape(-1, np.shape(m.breakdown.coefficients_V_per_m)[-1])[0]

    def eb(u):  # the seed's polynomial, evaluated here with numpy's polyval
        return float(np.polyval(coef, u))

    def residuals(l2):
        w1, w2, w11, w12, w22 = _ogden(x, l2)
        X = l2 * w2
        h22 = w22 - X / l2**2
        det = (w11 - X / x**2) * h22 - (w12 - 2 * X / (x * l2)) ** 2
        return [w1 - X / x - spec.min_stress_Pa, (eb(np.sqrt(x * l2)) / spec.breakdown_safety) ** 2 - X / eps,
                (det if h22 > 0 else -1.0) if force else h22]

    lo = x**-0.5
    r0 = residuals(lo)
    if r0[0] <= 0:
        return 0.0
    roots = []
    for k in range(3):
        hi = lo
        while residuals(hi)[k] > 0 and hi < 1e3 * lo:
            hi *= 1.05
        if residuals(hi)[k] > 0:
            continue
        roots.append(brentq(lambda l2: residuals(l2)[k], lo, hi, xtol=1e-15, rtol=1e-15))
    l2 = min(roots)
    return eps * x**2 * l2**3 * _ogden(x, l2)[1]


@pytest.mark.parametrize("lam_m, lam_min, safety, s_min, force", [(4.0, 1.0, 1.0, 0.0, False),
                                                                  (5.0, 1.3, 1.6, 2000.0, True),
                                                                  (3.0, 1.0, 2.5, 0.0, False)])
def test_the_envelope_is_the_area_of_the_allowable_region(lam_m, lam_min, safety, s_min, force):
    m = _membrane()
    spec = CycleSpec(lambda_m=lam_m, phi_in_V=1000.0, lambda_min=lam_min, breakdown_safety=safety,
                     min_stress_Pa=s_min, force_control=force)

    def integrand(x):  # s1(x, 0) - s1(x, D_up), with lambda2 of each from s2 = 0 (X = l2 W_2 on it)
        eps = float(m.permittivity_F_per_m[0])
        d2 = _edge_sq_brute(m, spec, x, force)
        l20 = x**-0.5
        if d2 == 0:
            return 0.0
        l2 = brentq(lambda y: eps * x**2 * y**3 * _ogden(x, y)[1] - d2, l20, 10 * l20, xtol=1e-15, rtol=1e-15)
        return _ogden(x, l20)[0] - (_ogden(x, l2)[0] - l2 * _ogden(x, l2)[1] / x)

    area = quad(integrand, lam_min, lam_m, limit=200, epsabs=0, epsrel=1e-10)[0] * m.volume_m3[0]
    assert envelope_energy_J(m, spec)[0] == pytest.approx(area, rel=1e-7)


def test_a_voltage_the_free_width_cannot_hold_fails_the_design(tmp_path):
    from typer.testing import CliRunner

    from degcli.cli.main import app

    cfg = write_seed_config(tmp_path, "uni", [('[cycle]', '[cycle]\nloading = "uniaxial"'),
                                              ('phi_in = "1 kV"', 'phi_in = "20 kV"')])
    r = CliRunner().invoke(app, ["cycle", "run", str(cfg), "--json", "--no-plot"])
    import json

    doc = json.loads(r.stdout)
    assert doc["within_limits"] is False and doc["violations"][0].startswith("instability along b->c")
    assert "no state holds that voltage" in doc["violations"][0]
    assert doc["energy_J"]["harvested"] is None


@pytest.mark.parametrize("edits, message", [
    ([('[cycle]', '[cycle]\nloading = "uniaxial"\ntransverse_stretch = 2.0')], "transverse_stretch: only a pure-shear"),
    ([('[cycle]', '[cycle]\nloading = "uniaxal"')], "did you mean 'uniaxial'"),
])
def test_bad_uniaxial_input_is_one_line_naming_the_key(tmp_path, edits, message):
    from typer.testing import CliRunner

    from degcli.cli.main import app

    cfg = write_seed_config(tmp_path, "bad", edits)
    r = CliRunner().invoke(app, ["cycle", "run", str(cfg), "--no-plot"])
    assert r.exit_code == 1
    assert message in r.output and len(r.output.strip().splitlines()) == 1


# --- against an independent implementation of section 9 (tests/uniaxial_reference.py: scipy only, scalar
# brute force: quad along every leg with lambda2 re-solved at each point) ------------------------------------

def _reference_pair(film, design, force=False):
    """The film and design of the reference as this package's membrane and cycle spec."""
    from degcli.core.breakdown import BreakdownFit
    from degcli.core.materials import Hyperelastic
    from degcli.core.membrane import Membrane

    model, p = film["material"]
    params = ({k: np.array([np.atleast_1d(v)], float) for k, v in p.items()} if model == "ogden"
              else {k: np.array([float(v)]) for k, v in p.items()})
    m = Membrane(Hyperelastic(model, params), np.array([film["eps"]]),
                 BreakdownFit(np.array([film["bd"]], float), (1.0, 5.0)), np.array([film["L1"]]),
                 np.array([film["L2"]]), np.array([film["L3"]]), loading=UNIAXIAL)
    phi_out = design["phi_out"]
    spec = CycleSpec(lambda_m=design["lambda_m"], phi_in_V=design["phi_in"], lambda_min=design["lambda_min"],
                     phi_out_V=np.nan if not np.isfinite(phi_out) else phi_out, breakdown_safety=design["safety"],
                     min_stress_Pa=design["s_min"], force_control=force)
    return m, spec


#: the reference's numbers for five designs (scripts/make_uniaxial_reference.py writes them: two minutes)
_STORED = Path(__file__).resolve().parent / "data" / "uniaxial_reference.json"


def _stored(k):
    import json

    row = json.loads(_STORED.read_text())[k]
    design = {key: (np.inf if v is None else v) for key, v in row["design"].items()}
    return row, row["film"], design


def _reference_designs():
    import uniaxial_reference as ref

    return ref.stored_designs()


def test_the_stored_reference_is_of_these_designs():
    for k, (film, design) in enumerate(_reference_designs()):
        _, f, d = _stored(k)
        assert f["material"][0] == film["material"][0] and d == design


@pytest.mark.parametrize("k", range(5))
def test_the_seed_cycle_agrees_with_an_independent_implementation(k):
    row, film, design = _stored(k)
    r_ref = row["seed"]
    m, spec = _reference_pair(film, design)
    r = run_cycle(m, spec, "seed")
    assert r.harvested_J[0] == pytest.approx(r_ref["harvested_J"], rel=1e-6)
    for key in ("c", "d_prime"):
        assert r.stretch[key][0] == pytest.approx(r_ref["states"][key]["l1"], rel=1e-6)
        assert r.displacement[key][0] == pytest.approx(r_ref["states"][key]["D"], rel=1e-6)
        assert r.transverse_stretch(key)[0] == pytest.approx(r_ref["states"][key]["l2"], rel=1e-6)
    scale = abs(r_ref["legs"][0]["mech_J"])
    for leg, leg_ref in zip(r.legs, r_ref["legs"]):
        assert leg.mechanical_work_J[0] == pytest.approx(leg_ref["mech_J"], rel=1e-6, abs=1e-9 * scale)
        assert leg.electrical_work_J[0] == pytest.approx(leg_ref["elec_J"], rel=1e-6, abs=1e-9 * scale)


@pytest.mark.parametrize("k", range(5))
@pytest.mark.parametrize("shape", ["constant_charge", "constant_voltage", "constant_field"])
def test_stored_textbook_shapes_and_envelope_agree(k, shape):
    """The envelope: the reference's lowest charge limit (tension, breakdown, output voltage) with its
    stretch-controlled runaway added (the width is free under either control, so it bounds the allowable
    region too), integrated by quad with the reference's own s1 and lambda2."""
    row, film, design = _stored(k)
    m, spec = _reference_pair(film, design)
    assert run_cycle(m, spec, shape).harvested_J[0] == pytest.approx(row["textbook"][shape], rel=1e-6)
    assert envelope_energy_J(m, spec)[0] == pytest.approx(row["envelope_J"], rel=1e-6)


@pytest.mark.parametrize("k", [2, 4])
@pytest.mark.parametrize("shape", ["constant_charge", "constant_voltage", "constant_field"])
def test_textbook_shapes_agree_with_the_reference_run_live(k, shape):
    import uniaxial_reference as ref

    film, design = _reference_designs()[k]
    r_ref = ref.textbook_cycle(film, design, shape)
    m, spec = _reference_pair(film, design)
    assert run_cycle(m, spec, shape).harvested_J[0] == pytest.approx(r_ref["harvested_J"], rel=1e-6)


def test_the_window_marks_the_limits_past_the_runaway():
    """The seed's strip at lambda_m = 4 runs away (5.84 kV) before breakdown or loss of tension: their
    charges lie past it, and the window says so rather than offer their lower voltages as larger phi_in."""
    import json

    from typer.testing import CliRunner

    from degcli.cli.main import app

    r = CliRunner().invoke(app, ["limits", str(Path(__file__).resolve().parents[1] / "configs" / "uniaxial.toml"),
                                 "--json"])
    w = json.loads(r.stdout)["window"]
    assert w["binding"] == "instability" and set(w["past_instability"]) == {"breakdown", "tension"}
    assert w["phi_in_max_V"] == pytest.approx(w["phi_in_max_instability_V"], rel=1e-12)
    assert w["phi_in_max_breakdown_V"] < w["phi_in_max_V"] and w["phi_in_max_tension_V"] < w["phi_in_max_V"]
    r = CliRunner().invoke(app, ["limits", str(Path(__file__).resolve().parents[1] / "configs" / "uniaxial.toml")])
    assert "(past the runaway)" in r.output


def test_a_gent_strip_near_its_lock_keeps_its_tension_curve():
    """Gent (Jlim = 20) locks at a uniaxial 4.75: the search for a curve's root stays where W is defined.
    For a model of I1 alone the strip loses tension (s_min = 0) where it is equal-biaxial, l2 = l1, so
    D_T^2 = eps l1^5 W_2(l1, l1); at l1 = 4 the lock comes before that (no loss of tension: inf)."""
    from degcli.core.breakdown import BreakdownFit
    from degcli.core.materials import Hyperelastic
    from degcli.core.membrane import Membrane

    m = Membrane(Hyperelastic("gent", {"mu": np.array([25e3]), "Jlim": np.array([20.0])}), np.array([4.832e-11]),
                 BreakdownFit(np.array([[16.4e6]]), (1.0, 5.0)), np.array([0.1]), np.array([0.02]),
                 np.array([1e-3]), loading=UNIAXIAL)
    lam = np.array([2.0, 3.0, 3.3, 4.0])
    d2 = limits.tension_boundary_sq(m, lam)
    w2 = m.material.planar(lam[:3], lam[:3], 1)[2]
    assert np.allclose(d2[:3], 4.832e-11 * lam[:3] ** 5 * w2, rtol=1e-10, atol=0)
    assert np.isinf(d2[3])


@pytest.mark.parametrize("edits", [[('phi_in = "1.5 kV"', 'phi_in = "7 kV"')],
                                   [('min_stress = "0 Pa"', 'min_stress = "100 kPa"')]])
def test_limits_of_a_design_without_a_state_or_a_window_exit_3(tmp_path, edits):
    from typer.testing import CliRunner

    from degcli.cli.main import app

    from conftest import write_seed_config

    cfg = write_seed_config(tmp_path, "u", edits, source=Path(__file__).resolve().parents[1] / "configs" / "uniaxial.toml")
    r = CliRunner().invoke(app, ["limits", str(cfg)])
    assert r.exit_code == 3, r.output
    assert "verdict: the cycle violates" in r.output


def test_the_pull_in_figure_of_a_strip_under_a_dead_load(tmp_path):
    from typer.testing import CliRunner

    from degcli.cli.main import app

    src = Path(__file__).resolve().parents[1] / "configs" / "uniaxial.toml"
    r = CliRunner().invoke(app, ["limits", str(src), "--plot", "--out", str(tmp_path), "--dead-load", "10 kPa"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "pull_in.png").stat().st_size > 0 and (tmp_path / "limits_region.png").stat().st_size > 0


@pytest.mark.parametrize("model", MODEL_PARAMS)
@pytest.mark.parametrize("force", [False, True])
def test_the_limit_curves_slopes_are_their_derivatives(model, force):
    """Each limit curve's slope (from its lambda2 and the residual's partial derivatives, no second root search) is
    the central difference of the curve itself, wherever the curve is smooth."""
    from degcli.core.legs import BoundaryLimits

    rng = np.random.default_rng(11)
    n = 60
    m = _membrane(model, n)
    top = 4.0 if np.all(np.isfinite(m.material.max_stretch())) else 6.5
    lam = rng.uniform(1.02, top, (4, n))
    b = BoundaryLimits(rng.uniform(-2e3, 5e3, n), rng.uniform(1.0, 2.0, n), rng.uniform(500.0, 6000.0, n),
                       np.full(n, force))
    for c in limits.CHARGE_LIMITS:
        if not c.applies(m):
            continue
        curve = c.curve(m, lam, b)
        h = 1e-6 * lam
        with np.errstate(invalid="ignore"):
            fd = (c.curve(m, lam + h, b) - c.curve(m, lam - h, b)) / (2 * h)
        smooth = np.isfinite(curve) & np.isfinite(fd)
        scale = np.maximum(np.abs(fd), np.abs(curve) / lam)[smooth]
        assert np.all(np.abs(c.slope(m, lam, b)[smooth] - fd[smooth]) <= 1e-5 * scale), c.name


def test_a_remembered_width_is_not_the_callers_to_change():
    """A free width's lambda2 is solved once per set of states and remembered by the film: asked again, the
    same values come back, each time in an array of the caller's own (changing it changes nothing kept)."""
    m = _membrane("ogden", 3)
    lam, D = np.array([2.0, 3.0, 4.0]), np.array([1e-4, 2e-4, 3e-4])
    first = m.transverse_stretch(lam, D)
    expected = [_l2_brentq(m, l1, d) for l1, d in zip(lam, D)]
    np.testing.assert_allclose(first, expected, rtol=1e-13)
    first *= 2.0
    np.testing.assert_allclose(m.transverse_stretch(lam, D), expected, rtol=1e-13)
    np.testing.assert_allclose(m.transverse_stretch(lam, 2 * D), [_l2_brentq(m, l1, 2 * d) for l1, d in zip(lam, D)],
                               rtol=1e-13)


@pytest.mark.parametrize("model", MODEL_PARAMS)
@pytest.mark.parametrize("bounds", [(0.0, 1.0, np.nan, False), (3e3, 1.3, 2500.0, True)])
def test_a_tabulated_curve_is_the_exact_one(model, bounds, monkeypatch):
    """At the stretches of one film, each limit curve comes from a table (interpolated and polished
    by a Newton step, or solved exactly where the table is not regular): the same lambda2 and D^2 as the root
    search at every stretch, across slack, locking and never-reached stretches alike, to 1e-12 (both are roots
    to the rounding of their residual: the instability's determinant is the worst conditioned)."""
    from degcli.core.legs import BoundaryLimits

    n = 256
    m = _membrane(model, n)
    top = float(np.ravel(m.loading.max_stretch(m.material))[0])
    lam = np.random.default_rng(5).uniform(1.0, min(top, 7.0), (32, n))
    if np.isfinite(top):  # up to the lock, where r_2 changes fast across a table's interval
        lam[-3:] = top * (1.0 - np.array([3e-2, 1e-2, 1e-3]))[:, None] * np.linspace(0.99, 1.0, n)
    s_min, safety, phi_out, force = bounds
    b = BoundaryLimits(np.full(n, s_min), np.full(n, safety), np.full(n, phi_out), np.full(n, force))
    assert limits._one_film(m, lam, b, b.force_control) is not None
    names = [c.name for c in limits.CHARGE_LIMITS if c.applies(m)]
    tabulated = {x: limits._free_curve(m, x, lam, b, b.force_control)[:2] for x in names}
    monkeypatch.setattr(limits, "_one_film", lambda *a: None)
    for x in names:
        d2, l2 = limits._free_curve(m, x, lam, b, b.force_control)[:2]
        t2, t_l2 = tabulated[x]
        assert np.array_equal(np.isfinite(l2), np.isfinite(t_l2)), x
        f = np.isfinite(l2)
        if not f.any():  # (no output voltage, or a limit never reached)
            continue
        np.testing.assert_allclose(t_l2[f], l2[f], rtol=1e-12, atol=0, err_msg=x)
        # (D^2 = eps l1^2 l2^3 W_2 is small, and its relative error large, where lambda2 is near the uncharged width)
        np.testing.assert_allclose(t2[f], d2[f], rtol=1e-12, atol=1e-12 * np.abs(d2[f]).max(), err_msg=x)


RUNAWAY_MATERIALS = [*MODEL_PARAMS.values(), ("mooney_rivlin", {"C10": 20e3, "C01": -2e3}),
                     ("mooney_rivlin", {"C10": 460e3, "C01": -265e3}), ("gent", {"mu": 3e4, "Jlim": 10.0}),
                     ("yeoh", {"C1": 2e4, "C2": -2e3, "C3": 50.0})]


@pytest.mark.parametrize("model, params", RUNAWAY_MATERIALS)
def test_the_tabulated_runaway_width_is_the_exact_one(model, params):
    """Where a strip held at a voltage runs away (the first root of W_22 - W_2 / l2, what a voltage's state is
    found below) comes from a table at one material's stretches: the root search's, to 1e-12, where it is
    finite and where it is not (a strip that never runs away; the last four do, from some stretch on)."""
    from degcli.core.materials import Hyperelastic

    mat = Hyperelastic(model, {k: np.asarray(v, float) for k, v in params.items()})
    top = float(np.ravel(UNIAXIAL.max_stretch(mat))[0])
    lam = np.concatenate([[1.0, 1.0 + 1e-12], np.random.default_rng(7).uniform(1.0, min(top, 7.0), 500)])
    with np.errstate(invalid="ignore"):
        tabulated = UNIAXIAL.runaway_transverse(mat, lam)
        exact = UNIAXIAL.first_root(mat, lam, lambda x1, x2, w: w[5] - w[2] / x2, order=2, pointwise=True)
    assert np.array_equal(np.isfinite(tabulated), np.isfinite(exact))
    f = np.isfinite(exact)
    np.testing.assert_allclose(tabulated[f], exact[f], rtol=1e-12, atol=0)


def test_designs_of_different_films_are_not_tabulated(monkeypatch):
    """A batch whose films differ (here the shear modulus) has no one curve: each design's is its own root search."""
    n = 200
    m = _membrane("neo_hookean", n)
    mu = np.linspace(20e3, 60e3, n)
    m = replace(m, material=replace(m.material, params={**m.material.params, "mu": mu}))
    lam = np.random.default_rng(2).uniform(1.1, 5.0, (32, n))
    b = limits._Bounds()
    assert limits._one_film(m, lam, b, None) is None
    d2 = limits._free_curve(m, limits.BREAKDOWN, lam, b)[0]
    monkeypatch.setattr(limits, "_one_film", lambda *a: None)  # (one design alone would be tabulated)
    for j in (0, n // 2, n - 1):
        alone = limits._free_curve(m.take([j]), limits.BREAKDOWN, lam[:, [j]], b)[0]
        np.testing.assert_allclose(d2[:, [j]], alone, rtol=1e-15)


@pytest.mark.parametrize("model", MODEL_PARAMS)
def test_a_root_search_at_the_open_points_alone_is_the_whole_grids(model):
    """Where the designs share one material, the width's root search evaluates only the points still open; it finds
    the same roots as the search on the whole grid."""
    n = 64
    m = _membrane(model, n)
    rng = np.random.default_rng(9)
    l1 = rng.uniform(1.05, 3.5, (8, n))
    target = rng.uniform(0.0, 5e-4, (8, n)) ** 2 / m.permittivity_F_per_m
    target[0, :5] = 0.0
    r = (lambda x1, x2, w, t: t - x1 * x1 * x2**3 * w[2])
    found = [UNIAXIAL.first_root(m.material, l1, r, order=1, args=(target,), pointwise=p) for p in (True, False)]
    assert m.material.one_design() is not None
    np.testing.assert_array_equal(found[0], found[1])


@pytest.mark.parametrize("model", MODEL_PARAMS)
def test_a_states_width_by_newton_is_the_root_the_march_brackets(model):
    """A state's width (one material for the batch) comes from Newton's method, checked against the march: the same
    lambda2 as the bracketing search, also where Newton's method gives up and the search takes over (a Gent film
    charged close to its lock)."""
    n = 2000
    m = _membrane(model, 1)
    rng = np.random.default_rng(4)
    l1 = rng.uniform(1.0, 5.0, n)
    D = 10.0 ** rng.uniform(-6.0, -2.0, n) * rng.choice([0.0, 1.0, 1.0, 1.0], n)
    l2 = UNIAXIAL.transverse_at(m.material, m.permittivity_F_per_m, l1, D)
    t = D * D / m.permittivity_F_per_m
    ref = UNIAXIAL.first_root(m.material, l1, lambda x1, x2, w, c: c - x1 * x1 * x2**3 * w[2], order=1,
                              sign_at_start=np.where(t > 0, 1.0, 0.0), args=(t,))
    assert np.array_equal(np.isfinite(l2), np.isfinite(ref))
    f = np.isfinite(ref)
    np.testing.assert_allclose(l2[f], ref[f], rtol=4e-15, atol=0)
    assert np.all(l2[D == 0] == UNIAXIAL.uncharged_transverse(l1[D == 0]))


def test_a_tabulated_root_does_not_depend_on_the_calls_before():
    """A film's table is kept and extended from call to call (an optimiser's generations), on nodes fixed in
    lambda1: a stretch's root is the same to the bit whichever stretches were asked for before."""
    from degcli.core import kinematics

    from degcli.core.legs import BoundaryLimits

    m = _membrane("ogden", 8)
    b = BoundaryLimits(np.full(8, -500.0), np.full(8, 1.3), np.full(8, 3000.0), np.full(8, True))
    for lam, before in [(np.linspace(2.0, 3.0, 40), np.linspace(1.0, 6.0, 7)),
                        # stretches at a multiple of the table's step, where q / step rounds up to it
                        (np.array([1.38, 1.4, 1.63, 1.9, 2.76, 2.8]), np.array([1.0, 4.0])),
                        # a table as long as one may be: these alone, or after stretches too far away to join them
                        (np.array([35.0, 38.0, 41.0, 45.0]), np.array([1.0, 30.0]))]:
        lam = lam[:, None] * np.ones(8)
        for name in (limits.TENSION, limits.BREAKDOWN, limits.OUTPUT_VOLTAGE, limits.INSTABILITY):
            kinematics._TABLES.clear()
            alone = limits._free_curve(m, name, lam, b, b.force_control)[:2]
            kinematics._TABLES.clear()
            limits._free_curve(m, name, before[:, None] * np.ones(8), b, b.force_control)
            after = limits._free_curve(m, name, lam, b, b.force_control)[:2]
            for x, y in zip(alone, after):
                np.testing.assert_array_equal(x, y, err_msg=f"{name} at {lam[:, 0]}")


def test_designs_of_different_films_with_states_of_no_charge_state():
    """A batch of different materials whose states include ones that do not exist (nan D): each width its own."""
    m = _membrane("neo_hookean", 3)
    m = replace(m, material=replace(m.material, params={"mu": np.array([2e4, 2.1e4, 2.2e4])}))
    l2 = m.transverse_stretch(np.full(3, 2.0), np.array([1e-5, np.nan, 1e-5]))
    assert np.isnan(l2[1])
    for j in (0, 2):
        np.testing.assert_allclose(l2[j], _l2_brentq(m.take([j]), 2.0, 1e-5), rtol=1e-13)


def test_a_batched_material_on_a_film_of_one_size_keeps_its_curves_shape():
    """A batch whose material is given per design (all the same) while the film's sizes are scalars: its curves
    have the stretches' shape and the root search's values."""
    n = 16
    m = _membrane("ogden", n)
    m = replace(m, permittivity_F_per_m=m.permittivity_F_per_m[0], L1_m=m.L1_m[0], L2_m=m.L2_m[0], L3_m=m.L3_m[0],
                density_kg_per_m3=np.nan, rupture_stretch=np.inf)
    lam = np.random.default_rng(1).uniform(1.1, 5.0, (40, n))
    b = limits._Bounds()
    for name in (limits.TENSION, limits.BREAKDOWN, limits.INSTABILITY):
        d2 = limits._free_curve(m, name, lam, b)[0]
        assert d2.shape == lam.shape
        alone = limits._free_curve(m.take([3]), name, lam[:, [3]], b)[0]
        np.testing.assert_allclose(d2[:, [3]], alone, rtol=1e-12)


def test_the_states_table_prints_a_width_free_of_stress_as_zero():
    """s2 = 0 to rounding at every state of a uniaxial strip: the table prints 0.000, never -0.000."""
    from pathlib import Path

    from typer.testing import CliRunner

    from degcli.cli.main import app

    cfg = Path(__file__).resolve().parents[1] / "configs" / "uniaxial.toml"
    r = CliRunner().invoke(app, ["cycle", "run", str(cfg), "--no-plot"])
    assert r.exit_code == 0 and "-0.000" not in r.output and " 0.000 " in r.output


def test_a_model_registered_again_under_its_name_gets_its_own_curves():
    """The tables a process keeps are by the material model itself: a model registered again under the same name
    and parameters (another energy) does not read the first one's curves."""
    from degcli.core.materials import Hyperelastic, Parameter, invariant_model, register_model, unregister_model

    def model(scale):
        def w(I1, I2, k):
            zero = 0.0 * I1
            return scale * k * (I1 - 3.0), scale * k + zero, zero, zero, zero, zero
        return invariant_model("twice", w, (Parameter("k", "pressure", fit_starts=(0.5,)),),
                               lambda k: 2.0 * scale * np.asarray(k, float), "a neo-Hookean film")

    lam = np.linspace(1.2, 4.0, 50)[:, None] * np.ones(4)
    curves = []
    for scale in (1.0, 2.0):
        register_model(model(scale))
        try:
            m = replace(_membrane("neo_hookean", 4), material=Hyperelastic("twice", {"k": np.full(4, 1e4)}))
            curves.append(limits._free_curve(m, limits.BREAKDOWN, lam, limits._Bounds())[0])
        finally:
            unregister_model("twice")
    m = replace(_membrane("neo_hookean", 4), material=Hyperelastic("neo_hookean", {"mu": np.full(4, 4e4)}))
    np.testing.assert_allclose(curves[1], limits._free_curve(m, limits.BREAKDOWN, lam, limits._Bounds())[0], rtol=1e-12)
    assert not np.allclose(curves[0], curves[1])


@pytest.mark.parametrize("model", MODEL_PARAMS)
def test_a_limit_residuals_partial_derivatives_are_its_differences(model):
    """The closed-form r_1, r_2 of the tension, breakdown and output-voltage residuals (their curves' slopes) are the
    central differences of the residuals themselves."""
    n = 50
    m = _membrane(model, n)
    rng = np.random.default_rng(8)
    l1 = rng.uniform(1.1, 3.5, n)
    l2 = l1**-0.5 * rng.uniform(1.01, 1.6, n)
    b = limits._Bounds(min_stress_Pa=np.full(n, 1e3), breakdown_safety=np.full(n, 1.3),
                       output_voltage_V=np.full(n, 4000.0))
    mat = m.material
    for name in (limits.TENSION, limits.BREAKDOWN, limits.OUTPUT_VOLTAGE):
        r, order = limits._free_residual(m, name, b, None)
        r1, r2 = limits._free_residual_partials(m, name, b)(l1, l2, mat.planar(l1, l2, 2, False))
        h1, h2 = 1e-6 * l1, 1e-6 * l2
        f1 = (r(l1 + h1, l2, mat.planar(l1 + h1, l2, order, False)) - r(l1 - h1, l2, mat.planar(l1 - h1, l2, order, False))) / (2 * h1)
        f2 = (r(l1, l2 + h2, mat.planar(l1, l2 + h2, order, False)) - r(l1, l2 - h2, mat.planar(l1, l2 - h2, order, False))) / (2 * h2)
        scale = np.abs(f1) + np.abs(f2)
        assert np.all(np.abs(r1 - f1) <= 1e-6 * scale), name
        assert np.all(np.abs(r2 - f2) <= 1e-6 * scale), name
    assert limits._free_residual_partials(m, limits.INSTABILITY, b) is None


MR_UNSTABLE = [('model = "ogden"', 'model = "mooney_rivlin"'),
               ('mu = ["29.54 kPa"]', 'C10 = "460 kPa"'), ("alpha = [1.615]", 'C01 = "-265 kPa"')]


@pytest.mark.parametrize("shape", ["envelope", "seed", "constant_charge"])
def test_a_strip_unstable_with_no_charge_fails_its_stability(tmp_path, shape):
    """A Mooney-Rivlin film with C01 < 0: W_22 = 8 (C10 + C01 l1^2) at the uncharged width, negative past
    l1 = sqrt(C10 / -C01) = 1.32, where nothing holds the width even with no charge (the Hessian of F over
    (lambda2, D) at D = 0 is W_22). Every state of a cycle from 1.5 to 4 is unstable: the design fails, the verdict
    says so, and the uncharged states' tension margins are W_1 at their uncharged width (the curves' roots,
    which find only states with W_2 < 0, lend them no width). deg limits names the instability as binding."""
    import json

    from typer.testing import CliRunner

    from degcli.cli.main import app

    src = Path(__file__).resolve().parents[1] / "configs" / "uniaxial.toml"
    cfg = write_seed_config(tmp_path, "mr", MR_UNSTABLE + [("[cycle]", f'[cycle]\nshape = "{shape}"')], source=src)
    r = CliRunner().invoke(app, ["cycle", "run", str(cfg), "--json", "--no-plot"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["within_limits"] is False
    assert any(v.startswith("instability") for v in doc["violations"]), doc["violations"]
    r = CliRunner().invoke(app, ["limits", str(cfg), "--json"])
    assert r.exit_code == 3, r.output
    doc = json.loads(r.stdout)
    C10, C01 = 460e3, -265e3
    for key, l1 in (("a", 1.5), ("b", 4.0)):
        row = doc["states"][key]
        l2 = l1**-0.5
        w1 = 2 * C10 * (l1 - 1 / (l1**3 * l2**2)) + 2 * C01 * (-1 / l1**3 + l1 * l2**2)
        assert row["stretch"] == l1 and row["tension_margin_Pa"] == pytest.approx(w1, rel=1e-12)
        assert row["emi_ratio"] == 0.0 and row["binding"] == "instability"
    assert doc["window"]["binding"] == "instability"
    r = CliRunner().invoke(app, ["cycle", "run", str(cfg), "--no-plot"])
    assert "unstable there even with no charge" in r.output


def test_a_stable_strip_with_no_charge_passes_its_stability():
    """The same film below l1 = 1.32 (W_22 > 0 uncharged): uncharged states are stable; and the neo-Hookean strip
    is stable uncharged at every stretch."""
    from degcli.core import margins

    m = _membrane("neo_hookean", 4)
    lam = np.linspace(1.0, 6.0, 4)
    s = margins.slacks(m, lam, np.zeros(4))
    assert np.all(np.isinf(s[limits.INSTABILITY]))
    mr = replace(m, material=replace(m.material, model="mooney_rivlin",
                                     params={"C10": np.full(4, 460e3), "C01": np.full(4, -265e3)}))
    lam = np.array([1.1, 1.3, 1.34, 2.0])
    s = margins.slacks(mr, lam, np.zeros(4))
    assert list(np.isinf(s[limits.INSTABILITY])) == [True, True, False, False]
    assert np.all(s[limits.INSTABILITY][2:] == -1.0)
    # the curve continues below 0 where the uncharged strip is unstable, as the springs' Hessian there has it
    d2 = limits.emi_boundary_sq(mr, lam[:, None] * np.ones(4))
    assert np.all(d2[:2] > 0) and np.all(d2[2:] < 0)
    l20 = lam**-0.5
    expected = mr.permittivity_F_per_m[0] * lam**2 * l20**4 * 8 * (460e3 - 265e3 * lam**2)
    np.testing.assert_allclose(d2[2:, 0], expected[2:], rtol=1e-12)


@pytest.mark.parametrize("shape", ["seed", "constant_voltage"])
def test_a_cycle_without_a_state_at_c_says_so_in_every_output(tmp_path, shape):
    """Past the runaway (7 kV: the strip holds at most 5.84 kV at lambda_m) no state holds phi_in: the tables print
    n/a, never nan; d' is "none", not "relaxed"; the peak voltage is not known (null), not the 0 kV of the legs
    that have states; the balance n/a; the figures are titled "no cycle" and frame the limits."""
    import json

    import matplotlib

    matplotlib.use("Agg")
    from typer.testing import CliRunner

    from degcli.cli.main import app

    src = Path(__file__).resolve().parents[1] / "configs" / "uniaxial.toml"
    cfg = write_seed_config(tmp_path, "u7", [('phi_in = "1.5 kV"', 'phi_in = "7 kV"'),
                                             ("[cycle]", f'[cycle]\nshape = "{shape}"')], source=src)
    r = CliRunner().invoke(app, ["cycle", "run", str(cfg), "--out", str(tmp_path / "figs")])
    assert r.exit_code == 0, r.output
    assert "nan" not in r.output and "n/a" in r.output
    assert "peak voltage and true field: n/a (not every state of the cycle exists)" in r.output
    assert "energy balance residual (mechanical net + electrical net, relative): n/a" in r.output
    if shape == "seed":
        assert "no state:" in r.output  # (the note, wrapped in its column)
    doc = json.loads(CliRunner().invoke(app, ["cycle", "run", str(cfg), "--json", "--no-plot"]).stdout)
    assert all(v is None for v in doc["peak"].values())
    assert doc["within_limits"] is False and doc["energy_J"]["harvested"] is None
    if shape == "seed":
        assert doc["d_prime_event"] == "none"
    from PIL import Image  # (matplotlib's own dependency)

    for name in ("stress_stretch.png", "voltage_charge.png"):
        assert Image.open(tmp_path / "figs" / name).size[0] > 500
    from degcli.design import Design
    from degcli.core.cycles import run_cycle as run
    from degcli.present.figures import stress_stretch, voltage_charge

    design = Design.load(cfg)
    membrane, spec = design.batch()
    result = run(membrane, spec, shape)
    ax = voltage_charge(result, title="t")
    assert ax.get_xlim()[1] > 1.0 and ax.get_ylim()[1] > 7.0  # the limits' frame (uC, kV), and phi_in within it
    texts = [t.get_text() for t in stress_stretch(result, title="t").texts]
    assert not any("nan" in t for t in texts)


def test_a_sweep_names_a_design_without_a_state_at_c():
    """In a sweep's columns d' of a design past the runaway is "none"; the others keep their events."""
    from degcli.design import Design
    from degcli.sweeps import make_axis, run_sweep

    design = Design.load(Path(__file__).resolve().parents[1] / "configs" / "uniaxial.toml")
    cols = run_sweep(design, [make_axis(design, "phi_in", "1 kV", "7 kV", steps=4)])
    events = list(cols["d_prime_event"])
    assert events[-1] == "none" and "none" not in events[:2] and all(isinstance(e, str) for e in events)


def test_the_envelope_of_a_strip_that_turns_unstable_with_no_charge_is_finite(tmp_path):
    """Mooney-Rivlin 20 / -2 kPa: the uncharged strip is unstable past lambda1 = sqrt(10), where the instability's
    first root jumps from the uncharged width to none; two corners of the lowest curve meet there, and the piece
    between them (1e-13 long) carries no charge. The envelope from 4 to 1.5 is then finite: 0.267106 J, as a
    quadrature of V0 integral [s1(D = 0) - s1(D_up)] dlambda1 by scipy found it independently."""
    import json

    from typer.testing import CliRunner

    from degcli.cli.main import app

    src = Path(__file__).resolve().parents[1] / "configs" / "uniaxial.toml"
    edits = [('model = "ogden"', 'model = "mooney_rivlin"'), ('mu = ["29.54 kPa"]', 'C10 = "20 kPa"'),
             ("alpha = [1.615]", 'C01 = "-2 kPa"'), ("[cycle]", '[cycle]\nshape = "envelope"')]
    cfg = write_seed_config(tmp_path, "mr2", edits, source=src)
    doc = json.loads(CliRunner().invoke(app, ["cycle", "run", str(cfg), "--json", "--no-plot"]).stdout)
    assert doc["envelope_J"] == pytest.approx(0.267106, rel=2e-6)
    assert doc["energy_J"]["harvested"] == pytest.approx(doc["envelope_J"], rel=1e-12)
    assert abs(doc["balance_residual"]) < 1e-9 and doc["within_limits"] is False


def test_an_uncharged_strip_whose_force_falls_with_its_stretch_is_unstable_under_force_control():
    """Ogden alpha = 0.5: along the uncharged strip dW_1/dl1 < 0 past about 3.5 (W_11 W_22 - W_12^2 < 0 with W_22 > 0),
    where a dead load cannot hold the stretch even with no charge: under force control the instability's curve is
    below 0 there, and uncharged states fail; under stretch control they are stable."""
    from degcli.core import margins

    m = replace(make_membrane("ogden", {"mu": [30e3], "alpha": [0.5]}, n=1), loading=UNIAXIAL)
    lam = np.array([2.0, 3.0, 4.0, 6.0])[:, None]
    w = m.material.planar(lam, lam**-0.5, 2, False)
    falls = (w[3] * w[5] - w[4] ** 2 < 0).ravel()
    assert list(falls) == [False, False, True, True] and np.all(w[5] > 0)
    force = np.array([True])
    assert list((limits.emi_boundary_sq(m, lam, force) < 0).ravel()) == list(falls)
    s = margins.slacks(m, lam, np.zeros((4, 1)), force=force)[limits.INSTABILITY].ravel()
    assert list(s == -1.0) == list(falls) and np.all(np.isinf(s[~falls]))
    assert np.all(np.isinf(margins.slacks(m, lam, np.zeros((4, 1)), force=np.array([False]))[limits.INSTABILITY]))


def test_a_charging_legs_samples_are_states_of_its_widths_and_hold_no_charge_where_it_has_none():
    """A charge at fixed stretch is sampled evenly in lambda2 where its charge changes (each D the one that holds
    its width, the widths remembered for the states), and evenly in D where it does not or an end is no state:
    a leg with no charge has exactly none at its samples (W_2 at the uncharged width is 0 only to rounding)."""
    m = _membrane("ogden", 4)
    lam = np.array([3.0, 3.0, 2.0, 2.5])
    D_start, D_end = np.array([0.0, 0.0, 2e-3, np.nan]), np.array([3e-3, 0.0, 0.0, 1e-3])
    D = m.charging_path(lam, D_start, D_end, 9)
    assert np.all(D[:, 1] == 0.0) and np.all(np.isnan(D[:, 3]))
    assert D[0, 0] == 0.0 and D[-1, 0] == 3e-3 and np.all(np.diff(D[:, 0]) > 0) and np.all(np.diff(D[:, 2]) < 0)
    l2 = m.transverse_stretch(lam[None], D)  # (the remembered widths)
    for j in (0, 2):
        np.testing.assert_allclose(l2[:, j], [_l2_brentq(m, lam[j], d) for d in D[:, j]], rtol=1e-12)
    np.testing.assert_allclose(np.diff(l2[:, 0]), np.diff(l2[:, 0])[0], rtol=1e-9)  # (evenly in lambda2)


def test_a_batch_gives_a_design_whose_leg_holds_no_charge_its_own_verdict():
    """A batch where one design's discharge leg holds no charge and another's does: each design's verdict is the
    one it gets alone (a strip just taut at a: its tension is the uncharged one there, not a charge's)."""
    from degcli.core.verdict import verdict
    from degcli.design import Design

    d = Design.load(Path(__file__).resolve().parents[1] / "configs" / "vhb4910.toml").replace(
        loading="uniaxial", shape="envelope")
    mem0, _ = d.batch(1)
    taut = float(np.ravel(mem0.loading.stress(mem0.material, np.array([1.5])))[0])
    values = {"cycle.lambda_min": np.array([1.5, 1.5]), "cycle.lambda_m": np.array([4.0, 4.0]),
              "cycle.min_stress": np.array([0.0, taut])}
    mem, spec = d.batch(2, values)
    both = verdict(run_cycle(mem, spec, "envelope")).within_limits
    alone = [bool(verdict(run_cycle(*d.batch(1, {k: v[[j]] for k, v in values.items()}), "envelope")).within_limits[0])
             for j in range(2)]
    assert both.tolist() == alone == [True, True]
