"""Loading modes (MODEL.md section 9): the kinematics layer, pure shear end to end, a fourth mode added in
a test as one local class, and the user's errors."""

import json
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np
import pytest
from typer.testing import CliRunner

from degcli.cli.main import app
from degcli.core import limits
from degcli.core.cycles import SHAPES, CycleSpec, run_cycle
from degcli.core.envelope import envelope_energy_J
from degcli.core.kinematics import EQUIBIAXIAL, Loading, PureShear, register_loading, unregister_loading
from degcli.core.margins import pull_in
from degcli.core.verdict import verdict

from conftest import MODEL_PARAMS, SEED_CONFIG, make_membrane, write_seed_config

runner = CliRunner()


@dataclass(frozen=True)
class PowerLaw(Loading):
    """A fourth planar mode, lambda2 = c lambda1^k: the whole of it is this class (no closed forms given,
    so the work along its curves is integrated by quadrature)."""

    c: float = 1.2
    k: float = 0.4

    name: ClassVar[str] = "test_power_law"
    label: ClassVar[str] = "power law"
    clamped: ClassVar[bool] = True

    def transverse(self, l1):
        l1 = np.asarray(l1, float)
        l2 = self.c * l1**self.k
        return l2, self.k * l2 / l1, self.k * (self.k - 1.0) * l2 / l1**2


@pytest.fixture
def power_law():
    register_loading(PowerLaw)
    yield PowerLaw()
    unregister_loading(PowerLaw.name)


@dataclass(frozen=True)
class _GenericEquibiaxial(Loading):
    """lambda2 = lambda1 declared as any other mode: its branches carry two viscous stretches."""

    name: ClassVar[str] = "generic_equibiaxial"

    def transverse(self, l1):
        l1 = np.asarray(l1, float)
        return l1, 1.0 + 0.0 * l1, 0.0 * l1


MODES = {"equibiaxial": EQUIBIAXIAL, "pure_shear_1": PureShear(1.0), "pure_shear_2.5": PureShear(2.5),
         "power_law": PowerLaw()}


def _membrane(mode, model="ogden", n=1):
    name, params = MODEL_PARAMS[model]
    return replace(make_membrane(name, params, n=n), loading=mode)


def _free_energy(m, l1, l2, D):
    """F(l1, l2, D) per MODEL.md section 9, from the material's planar energy."""
    return m.material.planar(l1, l2)[0] + D**2 / (2 * m.permittivity_F_per_m[0] * (l1 * l2) ** 2)


@pytest.mark.parametrize("mode", MODES.values(), ids=MODES.keys())
@pytest.mark.parametrize("model", MODEL_PARAMS)
def test_stresses_are_the_derivatives_of_the_free_energy(model, mode):
    m = _membrane(mode, model)
    rng = np.random.default_rng(1)
    l1 = rng.uniform(1.05, 3.5, 25)
    D = rng.uniform(0.0, 4e-4, 25)
    l2 = m.transverse_stretch(l1)
    h = 1e-6
    s1_fd = (_free_energy(m, l1 * (1 + h), l2, D) - _free_energy(m, l1 * (1 - h), l2, D)) / (2 * h * l1)
    s2_fd = (_free_energy(m, l1, l2 * (1 + h), D) - _free_energy(m, l1, l2 * (1 - h), D)) / (2 * h * l2)
    scale = np.abs(m.material.planar(l1, l2)[1]) + np.abs(s1_fd) + 1.0
    assert np.all(np.abs(m.nominal_stress(l1, D) - s1_fd) < 1e-6 * scale)
    assert np.all(np.abs(m.transverse_stress(l1, D) - s2_fd) < 1e-6 * scale)
    # the work conjugate is the total derivative along the mode, the field the derivative in D
    F = m.free_energy_density
    g_fd = (F(l1 * (1 + h), D) - F(l1 * (1 - h), D)) / (2 * h * l1)
    assert np.all(np.abs(m.work_stress(l1, D) - g_fd) < 1e-6 * scale)
    dD = 1e-7
    e_fd = (F(l1, D + dD) - F(l1, D - dD)) / (2 * dD)
    assert np.allclose(m.nominal_field(l1, D), e_fd, rtol=1e-6, atol=0)


def test_zero_charge_capacitance_follows_the_mode():
    lam = np.linspace(1.0, 5.0, 9)
    for mode, ratio in ((EQUIBIAXIAL, lam**4), (PureShear(1.0), lam**2), (PureShear(2.0), 4.0 * lam**2)):
        m = _membrane(mode)
        c0 = m.permittivity_F_per_m * m.area_m2 / m.L3_m
        assert np.allclose(m.capacitance(lam) / c0, ratio, rtol=1e-14, atol=0)


def test_equal_biaxial_is_a_mode_like_the_others():
    # the equal-biaxial mode's own fast forms agree with the generic planar ones (lambda2 = lambda1)
    lam = np.linspace(1.0, 4.5, 30)
    for model in MODEL_PARAMS:
        m = _membrane(EQUIBIAXIAL, model)
        g = _GenericEquibiaxial()
        for name in ("energy", "work_stress", "work_stiffness", "stress", "stress_derivative"):
            a, b = getattr(EQUIBIAXIAL, name)(m.material, lam), getattr(g, name)(m.material, lam)
            assert np.allclose(a, b, rtol=1e-10, atol=1e-9 * np.max(np.abs(a))), (model, name)


@pytest.mark.parametrize("mode", MODES.values(), ids=MODES.keys())
@pytest.mark.parametrize("shape", ["seed", "constant_charge", "constant_voltage", "constant_field", "envelope"])
def test_every_shape_closes_its_energy_balance_in_every_mode(shape, mode):
    n = 12
    rng = np.random.default_rng(7)
    m = _membrane(mode, "ogden", n)
    spec = CycleSpec(lambda_m=rng.uniform(2.0, 5.0, n), phi_in_V=rng.uniform(200.0, 4000.0, n),
                     lambda_min=rng.uniform(1.0, 1.6, n), phi_out_V=np.where(rng.random(n) < 0.3, 8000.0, np.nan),
                     force_control=rng.random(n) < 0.5)
    r = run_cycle(m, spec, shape)
    assert np.all(np.abs(r.balance_residual) < 1e-9)
    for leg in r.legs:  # each leg's work is the change of the free energy (F a state function)
        dF = m.volume_m3 * (m.free_energy_density(leg.end_stretch, leg.end_displacement)
                            - m.free_energy_density(leg.start_stretch, leg.start_displacement))
        total = leg.mechanical_work_J + leg.electrical_work_J
        assert np.allclose(total, dF, rtol=1e-9, atol=1e-12 * np.max(np.abs(r.legs[0].mechanical_work_J)))


@pytest.mark.parametrize("c", [1.0, 1.7, 3.0])
def test_pure_shear_textbook_shapes_meet_their_closed_forms(c):
    m = _membrane(PureShear(c))
    spec = CycleSpec(lambda_m=4.0, phi_in_V=1500.0, lambda_min=1.2)
    C1, C2 = m.capacitance(1.2)[0], m.capacitance(4.0)[0]
    Q = C2 * 1500.0
    assert run_cycle(m, spec, "constant_charge").harvested_J[0] == pytest.approx(Q**2 * (1 / C1 - 1 / C2) / 2, rel=1e-12)
    assert run_cycle(m, spec, "constant_voltage").harvested_J[0] == pytest.approx(1500.0**2 * (C2 - C1) / 2, rel=1e-12)
    E = 1500.0 * c * 4.0 / 1e-3  # the true field at c: phi a / L3
    expected = m.permittivity_F_per_m[0] * E**2 * m.volume_m3[0] * np.log(4.0 / 1.2)  # one working direction
    assert run_cycle(m, spec, "constant_field").harvested_J[0] == pytest.approx(expected, rel=1e-12)


def _edge_sq_brute(m, spec, lam):
    """D_up^2 from each limit's own condition, solved afresh: s1 = s_min, s2 = s_min (clamped), E = E_B / S."""
    eps = m.permittivity_F_per_m[0]
    l2 = m.transverse_stretch(lam)
    a = lam * l2
    w = m.material.planar(lam, l2)
    cands = [eps * a**2 * lam * (w[1] - spec.min_stress_Pa)]
    if m.loading.clamped:
        cands.append(eps * a**2 * l2 * (w[2] - spec.min_stress_Pa))
    eb = m.breakdown.field(np.sqrt(a)) / spec.breakdown_safety
    cands.append((eps * a * eb) ** 2)
    return np.maximum(np.min(cands, axis=0), 0.0)


@pytest.mark.parametrize("mode", MODES.values(), ids=MODES.keys())
@pytest.mark.parametrize("lam_m, lam_min, safety, s_min", [(4.0, 1.0, 1.0, 0.0), (5.0, 1.3, 1.6, 2000.0),
                                                           (3.0, 1.0, 2.5, 0.0)])
def test_the_envelope_is_the_area_of_the_allowable_region(mode, lam_m, lam_min, safety, s_min):
    from scipy.integrate import quad

    m = _membrane(mode)
    spec = CycleSpec(lambda_m=lam_m, phi_in_V=1000.0, lambda_min=lam_min, breakdown_safety=safety,
                     min_stress_Pa=s_min)

    def integrand(x):
        x = np.array([x])
        d2 = _edge_sq_brute(m, spec, x)
        return float(m.work_stress(x, 0.0)[0] - m.work_stress(x, np.sqrt(d2))[0])

    area = quad(integrand, lam_min, lam_m, limit=400, epsabs=0, epsrel=1e-11)[0] * m.volume_m3[0]
    assert envelope_energy_J(m, spec)[0] == pytest.approx(area, rel=1e-8)


def test_the_clamped_direction_going_slack_ends_the_open_circuit_first():
    # neo-Hookean strip clamped at lambda2 = c: D_T2^2 = eps mu (c^4 l1^2 - 1) < D_T1^2 = eps mu (c^2 l1^4 - 1)
    # for l1 > c, so the transverse direction goes slack first (where that is above c: enough charge);
    # the event is where D_T2 = D_m
    mu, c, eps = 2e4, 1.5, 4.832e-11
    m = replace(make_membrane("neo_hookean", {"mu": mu}), loading=PureShear(c))
    spec = CycleSpec(lambda_m=4.0, phi_in_V=2500.0)
    r = run_cycle(m, spec, "seed")
    assert r.event_names()[0] == "transverse_tension"
    D_m = r.displacement["c"][0]
    l1 = np.sqrt((D_m**2 / (eps * mu) + 1.0) / c**4)
    assert r.stretch["d_prime"][0] == pytest.approx(l1, rel=1e-11)
    assert abs(r.transverse_stress_Pa("d_prime")[0]) < 1e-9 * mu
    assert verdict(r).within_limits[0]


def test_a_neo_hookean_pure_shear_strip_never_pulls_in():
    for c in (1.0, 2.0, 3.5):
        m = replace(make_membrane("neo_hookean", {"mu": 2e4}), loading=PureShear(c))
        assert np.isnan(pull_in(m).stretch)
    # while the equal-biaxial neo-Hookean film pulls in at 2^(1/3)
    assert pull_in(make_membrane("neo_hookean", {"mu": 2e4})).stretch == pytest.approx(2 ** (1 / 3), rel=1e-9)


@pytest.mark.parametrize("load_Pa", [0.0, 1e3, 2e4])
def test_a_pure_shear_strip_under_a_dead_load_smaller_than_its_clamped_pull_rests_below_1(load_Pa):
    """A strip clamped at lambda2 = 3 carries s1 = mu (1 - 1/9) = 17.8 kPa along 1 at lambda1 = 1 (neo-Hookean): a
    smaller dead load lets it contract, to s1 = mu (l1 - 1/(l1^3 c^2)) = s_P below 1 (not "the load alone is more
    than the film holds"); a larger one stretches it above 1."""
    from degcli.core.margins import pull_in

    from conftest import make_membrane

    mu, c = 2e4, 3.0
    m = replace(make_membrane("neo_hookean", {"mu": mu}), loading=PureShear(c))
    p = pull_in(m, dead_stress_Pa=load_Pa)
    l1 = p.start_stretch
    assert mu * (l1 - 1.0 / (l1**3 * c**2)) == pytest.approx(load_Pa, abs=1e-9 * mu)
    assert (l1 < 1.0) == (load_Pa < mu * (1 - 1 / c**2))
    assert np.isnan(p.stretch)  # (a neo-Hookean strip in pure shear never pulls in)


def test_pure_shear_instability_is_the_hessian_over_the_free_variables():
    # force control: D^2 < eps lambda1^4 lambda2^2 W_11 (MODEL.md section 9)
    m = _membrane(PureShear(2.0))
    lam = np.linspace(1.1, 4.0, 7)
    eps = m.permittivity_F_per_m[0]
    W11 = m.material.planar(lam, 2.0)[3]
    assert np.allclose(limits.emi_boundary_sq(m, lam), eps * lam**4 * 4.0 * W11, rtol=1e-13, atol=0)
    # the Hessian of F - phi D / L3 over (lambda1, D) at fixed phi, by finite differences: singular on the curve
    F = m.free_energy_density
    for l1 in lam[::2]:
        D = np.sqrt(limits.emi_boundary_sq(m, l1))[0]
        h1, hD = 1e-4 * l1, 1e-4 * D
        f11 = (F(l1 + h1, D) - 2 * F(l1, D) + F(l1 - h1, D)) / h1**2
        fDD = (F(l1, D + hD) - 2 * F(l1, D) + F(l1, D - hD)) / hD**2
        f1D = (F(l1 + h1, D + hD) - F(l1 + h1, D - hD) - F(l1 - h1, D + hD) + F(l1 - h1, D - hD)) / (4 * h1 * hD)
        det = f11 * fDD - f1D**2
        assert abs(det[0]) < 1e-5 * f11[0] * fDD[0]


def test_a_fourth_mode_runs_every_shape_and_command(tmp_path, power_law):
    m = _membrane(power_law, "ogden", 4)
    spec = CycleSpec(lambda_m=np.array([3.0, 4.0, 4.5, 5.0]), phi_in_V=np.array([500.0, 1000.0, 2000.0, 3000.0]))
    for shape in SHAPES:
        r = run_cycle(m, spec, shape)
        assert np.all(np.abs(r.balance_residual) < 1e-9) and np.all(np.isfinite(r.harvested_J))
    cfg = write_seed_config(tmp_path, "power", [("[cycle]", '[cycle]\nloading = "test_power_law"')])
    res = runner.invoke(app, ["cycle", "run", str(cfg), "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["loading"] == "test_power_law"
    assert doc["states"]["b"]["transverse_stretch"] == pytest.approx(1.2 * 4.0**0.4)
    res = runner.invoke(app, ["limits", str(cfg), "--json"])
    assert res.exit_code in (0, 3) and "transverse_tension" in json.loads(res.stdout)["states"]["c"]["slack"]


def _cli_json(*args):
    res = runner.invoke(app, list(args))
    assert res.exit_code in (0, 3), res.output
    return json.loads(res.stdout)


def test_pure_shear_documents_and_tables(tmp_path):
    cfg = write_seed_config(tmp_path, "ps", [("[cycle]", '[cycle]\nloading = "pure_shear"\ntransverse_stretch = 2.0')])
    doc = _cli_json("cycle", "run", str(cfg), "--json", "--no-plot")
    assert doc["loading"] == "pure_shear" and doc["transverse_stretch"] == 2.0
    for key, row in doc["states"].items():
        assert row["transverse_stretch"] == 2.0
        assert row["thickness_stretch"] == pytest.approx(1.0 / (2.0 * row["stretch"]), rel=1e-14)
    assert abs(doc["states"]["d_prime"]["nominal_stress_Pa"]) < 1e-6  # tension lost at d' (s1 = 0)
    lim = _cli_json("limits", str(cfg), "--json")
    assert lim["loading"] == "pure_shear"
    assert lim["window"]["binding"] == "transverse_tension"
    assert lim["window"]["phi_in_max_transverse_tension_V"] == pytest.approx(lim["window"]["phi_in_max_V"])
    assert "transverse_tension_margin_Pa" in lim["states"]["c"]
    res = runner.invoke(app, ["cycle", "run", str(cfg), "--no-plot"])
    assert "pure shear, lambda2 = 2" in res.stdout and "lambda2" in res.stdout
    # the equal-biaxial document names its mode and gives lambda2 = lambda1
    eb = _cli_json("cycle", "run", str(SEED_CONFIG), "--json", "--no-plot")
    assert eb["loading"] == "equibiaxial" and "transverse_stretch" not in eb
    assert eb["states"]["b"]["transverse_stretch"] == eb["states"]["b"]["stretch"]
    assert eb["states"]["b"]["transverse_stress_Pa"] == eb["states"]["b"]["nominal_stress_Pa"]


def test_the_transverse_stretch_is_a_design_parameter(tmp_path):
    cfg = write_seed_config(tmp_path, "ps", [("[cycle]", '[cycle]\nloading = "pure_shear"')])
    sweep = _cli_json("sweep", "transverse_stretch", "--from", "1", "--to", "3", "--steps", "3", "-c", str(cfg),
                      "--json", "--no-plot")
    assert sweep["parameters"] == ["cycle.transverse_stretch"]
    harvest = [p["energy_J.harvested"] for p in sweep["points"]]
    one = _cli_json("cycle", "run", str(write_seed_config(tmp_path, "ps2", [
        ("[cycle]", '[cycle]\nloading = "pure_shear"\ntransverse_stretch = 2')])), "--json", "--no-plot")
    assert harvest[1] == pytest.approx(one["energy_J"]["harvested"], rel=1e-12)
    assert harvest[0] < harvest[1] < harvest[2]  # a wider prestretch holds more charge before going slack
    opt = _cli_json("optimize", str(cfg), "--vary", "transverse_stretch=1..3", "--vary", "phi_in", "--json")
    assert opt["best"]["cycle.transverse_stretch"] == pytest.approx(3.0, rel=1e-6)
    assert opt["fraction_of_envelope"] == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("edits, message", [
    ([("[cycle]", '[cycle]\ntransverse_stretch = 2.0')], "cycle.transverse_stretch: only a pure-shear strip has one"),
    ([("[cycle]", '[cycle]\nloading = "pure_shear"\ntransverse_stretch = 0.8')],
     "cycle.transverse_stretch: must be at least 1"),
    ([("[cycle]", '[cycle]\nloading = "pure_shear"\ntransverse_stretch = "wide"')], "cycle.transverse_stretch"),
    ([("[cycle]", '[cycle]\nloading = "pure_shear"\ntransverse_stretch = nan')], "cycle.transverse_stretch"),
    ([("[cycle]", '[cycle]\nloading = "pure_sheer"')], "did you mean 'pure_shear'?"),
    ([("[cycle]", '[cycle]\nloading = 3')], "cycle.loading"),
])
def test_bad_loading_input_is_one_line_naming_the_key(tmp_path, edits, message):
    cfg = write_seed_config(tmp_path, "bad", edits)
    res = runner.invoke(app, ["cycle", "run", str(cfg), "--no-plot"])
    assert res.exit_code == 1, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in res.output


def test_a_transverse_stretch_swept_on_an_equal_biaxial_film_is_refused():
    res = runner.invoke(app, ["sweep", "transverse_stretch", "--from", "1", "--to", "2", "--steps", "2", "--no-plot"])
    assert res.exit_code == 1 and "only a pure_shear film has it" in res.stderr


# --- in time: two viscous stretches per branch, the isotropic flow (MODEL.md section 9) ----------------------

BRANCH_G, BRANCH_TAU = np.array([12e3, 6e3]), np.array([0.2, 3.0])


def _in_time(mode, n=1, lam_min=1.5, lam_m=4.0, phi=1000.0, f=1.0):
    from degcli.core.viscoelastic import Branches

    m = replace(_membrane(mode, "ogden", n), branches=Branches(BRANCH_G, BRANCH_TAU))
    spec = CycleSpec(lambda_m=np.full(n, lam_m), phi_in_V=np.full(n, phi), lambda_min=np.full(n, lam_min),
                     frequency_Hz=np.full(n, f))
    return m, spec


@pytest.mark.parametrize("shape", ["seed", "constant_charge", "envelope"])
def test_two_viscous_stretches_reduce_to_section_7_equal_biaxially(shape):
    m, spec = _in_time(EQUIBIAXIAL)
    one = run_cycle(m, spec, shape)
    two = run_cycle(replace(m, loading=_GenericEquibiaxial()), spec, shape)
    assert type(two.legs) is tuple and two.start_log_xi.shape[1] == 2 * one.start_log_xi.shape[1]
    N = BRANCH_G.size
    assert np.allclose(two.start_log_xi[:, :N], two.start_log_xi[:, N:], rtol=0, atol=1e-10)  # xi1 = xi2
    assert np.allclose(two.start_log_xi[:, :N], one.start_log_xi, rtol=0, atol=1e-9)
    for a, b in ((one.harvested_J, two.harvested_J), (one.viscous_J, two.viscous_J)):
        assert np.allclose(a, b, rtol=1e-8, atol=0)


@pytest.mark.parametrize("shape", ["seed", "constant_charge", "constant_voltage", "constant_field", "envelope"])
def test_pure_shear_in_time_closes_its_balance_and_dissipates(shape):
    m, spec = _in_time(PureShear(np.array([1.0, 2.0, 3.0])), n=3, lam_min=np.array([1.5, 1.5, 2.0]),
                       lam_m=np.array([4.0, 3.5, 4.5]), f=np.array([0.5, 1.0, 4.0]))
    r = run_cycle(m, spec, shape)
    assert np.all(np.abs(r.balance_residual) < 1e-6)
    assert np.all(r.viscous_J > 0) and np.all(r.steady_found)
    assert np.all(r.first_cycle.viscous_J > 0)


def _reference_pure_shear_cycle(G, tau, c, lam_min, lam_m, f, e0, V0):
    """One uncharged-in-the-branches cycle (the stretch a -> b over half the period and back) by scipy's
    solve_ivp, from MODEL.md section 9 alone: the viscous stretches' flow and the dissipation."""
    from scipy.integrate import solve_ivp

    N = G.size
    half = 0.5 / f

    def lam_at(t):
        return lam_m - (lam_m - lam_min) * abs(t - half) / half

    def rhs(t, y):
        l1 = lam_at(t)
        xi1, xi2 = np.exp(y[:N]), np.exp(y[N:2 * N])
        x1, x2 = (l1 / xi1) ** 2, (c / xi2) ** 2
        x3 = 1.0 / (x1 * x2)
        mean = (x1 + x2 + x3) / 3
        d1, d2 = (2 * x1 - x2 - x3) / (6 * tau), (2 * x2 - x1 - x3) / (6 * tau)
        diss = np.sum(G / (2 * tau) * ((x1 - mean) ** 2 + (x2 - mean) ** 2 + (x3 - mean) ** 2))
        return np.concatenate([d1, d2, [diss]])

    y = np.concatenate([e0, [0.0]])
    for t0, t1 in ((0.0, half), (half, 2 * half)):
        y = solve_ivp(rhs, (t0, t1), y, method="Radau", rtol=1e-11, atol=1e-13).y[:, -1]
    return y[:2 * N], V0 * y[-1]


def test_pure_shear_branches_agree_with_solve_ivp():
    c = 2.0
    m, spec = _in_time(PureShear(c), lam_min=1.5, lam_m=4.0, f=1.0)
    r = run_cycle(m, spec, "constant_charge")
    e0 = r.start_log_xi[0]
    N = BRANCH_G.size
    assert np.all(e0[N:] < np.log(c))  # the clamped direction flows too: xi2 falls below lambda2
    end, viscous = _reference_pure_shear_cycle(BRANCH_G, BRANCH_TAU, c, 1.5, 4.0, 1.0, e0, m.volume_m3[0])
    assert end == pytest.approx(e0, abs=1e-8)  # the engine's start repeats: its periodic steady state
    assert r.viscous_J[0] == pytest.approx(viscous, rel=1e-6)


def test_pure_shear_in_time_from_the_command_line(tmp_path):
    from pathlib import Path

    text = (Path(SEED_CONFIG).parent / "vhb4910_viscoelastic.toml").read_text()
    cfg = tmp_path / "ve.toml"
    cfg.write_text(text.replace("[cycle]", '[cycle]\nloading = "pure_shear"\ntransverse_stretch = 2.0', 1))
    doc = _cli_json("cycle", "run", str(cfg), "--json", "--no-plot")
    assert doc["loading"] == "pure_shear" and abs(doc["balance_residual"]) < 1e-6
    assert doc["energy_J"]["dissipated_viscous"] > 0
    lim = _cli_json("limits", str(cfg), "--json")
    assert "transverse_tension_margin_Pa" in lim["states"]["c"]


def test_the_pure_shear_fit_uses_the_cycles_branch_law():
    # deg fit viscoelastic --mode planar: the branch stress of a pure-shear test (lambda2 = 1) is the cycle's
    from degcli.fit.viscoelastic import branch_responses

    m, spec = _in_time(PureShear(1.0), lam_min=1.5, lam_m=4.0, f=0.5)
    first = run_cycle(m, spec, "constant_charge").first_cycle  # from a relaxed film
    up = first.series[0]
    t, lam = up.t[:, 0], up.lam[:, 0]
    phi = branch_responses(t, lam, BRANCH_TAU, "planar", substeps=4)
    assert phi @ BRANCH_G == pytest.approx(up.branch_stress[:, 0], rel=2e-4, abs=1e-6 * BRANCH_G.sum())


def test_a_sweep_table_never_cuts_a_number():
    from rich.console import Console

    from degcli.design import Design
    from degcli.present.tables import SWEEP_EXTRA, sweep_table
    from degcli.sweeps import make_axis

    design = Design.load().replace(loading="pure_shear", transverse_stretch=2.0)
    axes = [make_axis(design, "transverse_stretch", 1.0, 3.0, steps=3)]
    cols = {"cycle.transverse_stretch": np.array([1.0, 2.0, 3.0]),
            "energy_J.harvested": np.array([0.000696531234, 0.003854, 0.0086698]),
            "energy_density.J_per_g": np.full(3, np.nan), "within_limits": np.array([False, True, True])}
    for c, *_ in SWEEP_EXTRA:  # every column a shape may add, the longest event name among them
        cols[c] = np.array(["transverse_tension"] * 3, dtype=object) if c == "d_prime_event" else np.full(3, 12345.678)
    console = Console(width=110, record=True, highlight=False)
    console.print(sweep_table(axes, cols, best=2))
    text = console.export_text()
    assert "0.00069653" in text and "0.0086698" in text and "…" not in text
    assert "not shown for width" in text and max(len(line) for line in text.splitlines()) <= 110


def test_the_review_findings_stay_fixed(tmp_path):
    # the breakdown fit's range is checked where the fit is evaluated, sqrt(lambda1 lambda2)
    cfg = write_seed_config(tmp_path, "wide", [("[cycle]", '[cycle]\nloading = "pure_shear"'),
                                               ("lambda_m = 4.0", "lambda_m = 6.0")])
    doc = _cli_json("cycle", "run", str(cfg), "--json", "--no-plot")
    assert not any("breakdown fit" in w for w in doc["warnings"])  # sqrt(6) is inside [1, 5]
    # a sweep of the transverse stretch with no range given starts from an unstretched width
    sweep = _cli_json("sweep", "transverse_stretch", "--steps", "3", "-c", str(cfg), "--json", "--no-plot")
    assert [p["cycle.transverse_stretch"] for p in sweep["points"]] == pytest.approx([1.0, 2.5, 4.0])
    # a batch whose designs differ only in their transverse stretch (every other field a scalar)
    from degcli.core.breakdown import BreakdownFit
    from degcli.core.materials import Hyperelastic
    from degcli.core.membrane import Membrane

    scalar = Membrane(Hyperelastic("ogden", {"mu": [29.54e3], "alpha": [1.615]}), 4.832e-11,
                      BreakdownFit(np.array([-0.16667, 2.5257, 9.7024, 16.4]) * 1e6, (1.0, 5.0)), 0.04, 0.04, 1e-3)
    m = replace(scalar, loading=PureShear(np.array([1.0, 1.5, 2.0])))
    spec = CycleSpec(lambda_m=4.0, phi_in_V=1000.0)
    for shape in ("seed", "constant_charge"):
        r = run_cycle(m, spec, shape)
        assert r.size == 3 and np.size(r.harvested_J) == 3
        for i in range(3):
            one = run_cycle(replace(scalar, loading=PureShear(float(m.loading.transverse_stretch_value[i]))),
                            spec, shape)
            assert r.harvested_J[i] == pytest.approx(one.harvested_J[0], rel=1e-12)
    assert np.size(envelope_energy_J(m, spec)) == 3
    # a width held beyond the rupture stretch leaves no allowable state
    wide = replace(make_membrane(rupture=2.5), loading=PureShear(3.0))
    assert envelope_energy_J(wide, CycleSpec(lambda_m=2.0, phi_in_V=500.0))[0] == 0.0


@pytest.mark.parametrize("shape", ["seed", "constant_voltage", "envelope"])
def test_the_peak_voltage_and_field_of_a_cycle(shape):
    m = make_membrane()
    r = run_cycle(m, CycleSpec(lambda_m=4.0, phi_in_V=1000.0), shape)
    peaks = r.peaks()
    v, leg, lam = (x[0] for x in peaks["voltage_V"])
    dense = max(float(np.max(np.abs(m.voltage(*np.broadcast_arrays(*x.sample(40001)))))) for x in r.legs)
    assert v == pytest.approx(dense, rel=1e-4) and v >= max(abs(r.voltage_V(s.key)[0]) for s in r.states)
    field = peaks["true_field_V_per_m"][0][0]
    assert field >= max(abs(r.true_field_V_per_m(s.key)[0]) for s in r.states) * (1 - 1e-12)
    if shape == "seed":  # the seed passes 15.4 kV relaxing along the edge, above d' (9.05 kV)
        assert r.legs[int(leg)].name == "d'->a" and v == pytest.approx(15405.3, rel=1e-4)
        assert r.voltage_V("d_prime")[0] < 0.6 * v


def test_a_design_that_fails_is_not_presented_as_a_success(tmp_path):
    # the seed film at 20 um and 1 kV: 800 MV/m at c against a breakdown of 85 MV/m
    cfg = write_seed_config(tmp_path, "thin", [('L3 = "1 mm"', 'L3 = "20 um"')])
    res = runner.invoke(app, ["cycle", "run", str(cfg), "--no-plot"])
    assert res.exit_code == 0  # computed and reported; deg limits is the gate
    lines = res.stdout.splitlines()
    assert lines[1].startswith("verdict: violates breakdown")
    assert "harvested if the limits held" in res.stdout and "n/a: the cycle leaves its limits" in res.stdout
    doc = _cli_json("cycle", "run", str(cfg), "--json", "--no-plot")
    assert doc["fraction_of_envelope"] is None and "breakdown" in doc["fraction_of_envelope_reason"]
    cmp = runner.invoke(app, ["cycle", "compare", str(cfg), "--no-plot"])
    assert "n/a (violates)" in cmp.stdout and "%" not in cmp.stdout.split("verdict")[0]
    lim = runner.invoke(app, ["limits", str(cfg)])
    assert lim.exit_code == 3 and "so it is no fraction" in lim.stdout.replace("\n", " ")


@pytest.mark.parametrize("model", sorted(MODEL_PARAMS))
@pytest.mark.parametrize("second", [("11", "12"), ("22",), ("12",), ()])
def test_fewer_second_derivatives_are_the_same_ones(model, second):
    """A planar evaluation asked for some second derivatives gives those exactly as the full one does (the
    others may be left out: None)."""
    mat = _membrane(EQUIBIAXIAL, model).material
    l1, l2 = np.linspace(1.05, 4.0, 9)[:, None], np.array([0.6, 1.0, 2.3])
    full = mat.planar(l1, l2, 2, False)
    some = mat.planar(l1, l2, 2, False, second=second)
    for k, name in zip((3, 4, 5), ("11", "12", "22")):
        if name in second:
            assert np.array_equal(some[k], full[k])
        else:
            assert some[k] is None or np.array_equal(some[k], full[k])
    assert np.array_equal(some[1], full[1]) and np.array_equal(some[2], full[2])
