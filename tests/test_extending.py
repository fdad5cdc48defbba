"""Adding a material model or a cycle shape is a local change: each is registered here, inside the
test, and every command and table works on it with no other edit."""

import json
from pathlib import Path
from dataclasses import dataclass

import numpy as np
import pytest
from typer.testing import CliRunner

from degcli.cli.main import app
from degcli.core import legs as L
from degcli.core.cycles import CycleResult, CycleSpec, State, batch_size, register_shape, unregister_shape
from degcli.core.materials import Parameter, invariant_model, register_model, unregister_model
from degcli.core.verdict import leg_worst, verdict
from degcli.design import Design

from conftest import make_membrane, write_seed_config

runner = CliRunner()


def toy(I1, I2, k):
    """W = k (I1 - 3): a neo-Hookean film with shear modulus 2 k."""
    zero = 0.0 * I1
    return k * (I1 - 3.0), k + zero, zero, zero, zero, zero


@pytest.fixture
def toy_model():
    register_model(invariant_model("toy", toy, (Parameter("k", "pressure", fit_starts=(0.5,)),),
                                   lambda k: 2.0 * np.asarray(k, float), "toy, W = k (I1 - 3)"))
    yield
    unregister_model("toy")


def _toy_config(tmp_path):
    return write_seed_config(tmp_path, "toy", [
        ('model = "ogden"', 'model = "toy"'),
        ('mu = ["29.54 kPa"]              # lists of equal length, one entry per term\nalpha = [1.615]', 'k = "10 kPa"'),
    ])


def test_a_model_registered_in_a_test_runs_every_command(tmp_path, toy_model):
    cfg = _toy_config(tmp_path)
    res = runner.invoke(app, ["cycle", "run", str(cfg), "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    # the toy film is the neo-Hookean film with mu = 2 k: the same cycle
    nh = write_seed_config(tmp_path, "nh", [
        ('model = "ogden"', 'model = "neo_hookean"'),
        ('mu = ["29.54 kPa"]              # lists of equal length, one entry per term\nalpha = [1.615]', 'mu = "20 kPa"'),
    ])
    ref = json.loads(runner.invoke(app, ["cycle", "run", str(nh), "--json", "--no-plot"]).stdout)
    assert doc["energy_J"]["harvested"] == pytest.approx(ref["energy_J"]["harvested"], rel=1e-12)
    assert abs(doc["balance_residual"]) < 1e-12

    res = runner.invoke(app, ["sweep", "k", "--from", "5 kPa", "--to", "20 kPa", "--steps", "4", "-c", str(cfg),
                              "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    sweep = json.loads(res.stdout)
    assert sweep["parameters"] == ["material.k"]
    assert [p["material.k"] for p in sweep["points"]] == pytest.approx([5e3, 10e3, 15e3, 20e3])
    assert sweep["points"][1]["energy_J.harvested"] == pytest.approx(doc["energy_J"]["harvested"], rel=1e-12)

    res = runner.invoke(app, ["limits", str(cfg), "--json"])
    assert res.exit_code in (0, 3), res.output
    assert json.loads(res.stdout)["window"]["phi_in_max_V"] > 0

    lam = np.linspace(1.1, 4.0, 20)
    data = tmp_path / "toy.csv"
    data.write_text("stretch,stress_kPa\n" + "\n".join(f"{x},{2 * 12.0 * (x - x**-2)}" for x in lam) + "\n")
    res = runner.invoke(app, ["fit", "tensile", str(data), "--model", "toy", "--json"])
    assert res.exit_code == 0, res.output
    fit = json.loads(res.stdout)
    assert fit["parameters"]["k"] == pytest.approx(12e3, rel=1e-6)
    assert 'k = "12 kPa"' in fit["toml"]  # the writer takes the unit from the registry


def test_an_unknown_model_names_the_registered_ones(tmp_path):
    res = runner.invoke(app, ["fit", "tensile", "x.csv", "--model", "toy"])
    assert res.exit_code != 0 and "ogden" in res.output


@dataclass(frozen=True)
class TwoBattery(CycleResult):
    """Prime at lambda_m from phi_in, relax on open circuit up to phi_out, then at phi_out to lambda_min."""

    shape = "test_two_battery"
    states = (State("a", "a"), State("b", "b"), State("c", "c"), State("d", "d"), State("e", "e"), State("f", "f"))

    @classmethod
    def run(cls, membrane, spec):
        n = batch_size(membrane, spec)
        spec = spec.broadcast(n)
        lam_m, lam_1, phi_in, phi_out = spec.lambda_m, spec.lambda_min, spec.phi_in_V, spec.phi_out_V
        D_c = membrane.displacement_at_voltage(lam_m, phi_in)
        lam_2 = lam_m * (phi_in / phi_out) ** 0.25
        D_e = membrane.displacement_at_voltage(lam_1, phi_out)
        zero = np.zeros(n)
        legs = (
            L.stretch_at_fixed_charge("a->b", membrane, np.ones(n), lam_m, zero),
            L.charge_at_fixed_stretch("b->c", membrane, lam_m, zero, D_c),
            L.stretch_at_fixed_charge("c->d", membrane, lam_m, lam_2, D_c),
            L.stretch_at_fixed_voltage("d->e", membrane, lam_2, lam_1, phi_out),
            L.charge_at_fixed_stretch("e->f", membrane, lam_1, D_e, zero),
            L.stretch_at_fixed_charge("f->a", membrane, lam_1, np.ones(n), zero),
        )
        stretch = {"a": np.ones(n), "b": lam_m, "c": lam_m, "d": lam_2, "e": lam_1, "f": lam_1}
        D = {"a": zero, "b": zero, "c": D_c, "d": D_c, "e": D_e, "f": zero}
        return cls(membrane, spec, stretch, D, legs)


@pytest.fixture(autouse=True)
def two_battery_shape():
    """The shape registered for each test of this module only: no other test sees it, in any order."""
    register_shape(TwoBattery)
    yield TwoBattery
    unregister_shape("test_two_battery")


def test_a_shape_defined_in_a_test_gets_tables_margins_and_figures():
    from degcli.present import figures, report, tables

    m = make_membrane()
    r = TwoBattery.run(m, CycleSpec(lambda_m=4.0, phi_in_V=1000.0, lambda_min=2.5, phi_out_V=3000.0))
    assert abs(r.balance_residual[0]) < 1e-12 and r.harvested_J[0] > 0
    doc = report.cycle_document(r, "t", "VHB")
    assert list(doc["states"]) == ["a", "b", "c", "d", "e", "f"]
    assert [leg["name"] for leg in doc["legs"]] == ["a->b", "b->c", "c->d", "d->e", "e->f", "f->a"]
    assert doc["legs"][3]["start"] == "d" and doc["legs"][3]["end"] == "e"
    assert doc["energy_J"]["harvested"] == pytest.approx(r.harvested_J[0])
    states, energy = tables.states_table(r, doc), tables.energy_table(r, doc)
    assert states.row_count == 6 and energy.row_count > 6
    from degcli.core.analysis import analyse_limits

    lim = report.limits_document(analyse_limits(r), "t")
    assert set(lim["legs"]) == {"a_b", "b_c", "c_d", "d_e", "e_f", "f_a"}
    assert isinstance(lim["within_limits"], bool)
    assert set(leg_worst(r)) == {"a->b", "b->c", "c->d", "d->e", "e->f", "f->a"}
    ax = figures.stress_stretch(r)
    texts = [t.get_text() for t in ax.texts]
    assert {"a", "c", "d"} <= set(texts) and "cycle" in [line.get_label() for line in ax.get_lines()]
    ax = figures.voltage_charge(r)
    assert "e" in " ".join(t.get_text() for t in ax.texts)
    assert figures.region(r).axes


def test_a_shape_is_chosen_in_the_config(tmp_path):
    cfg = write_seed_config(tmp_path, "two", [("[cycle]", '[cycle]\nshape = "test_two_battery"'),
                                              ("lambda_min = 1.0", "lambda_min = 2.5"),
                                              ('# phi_out = "5 kV"', 'phi_out = "3 kV"')])
    res = runner.invoke(app, ["cycle", "run", str(cfg), "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["shape"] == "test_two_battery"
    bad = write_seed_config(tmp_path, "bad", [("[cycle]", '[cycle]\nshape = "oval"')])
    res = runner.invoke(app, ["cycle", "run", str(bad), "--no-plot"])
    assert res.exit_code == 1 and "cycle.shape: 'oval' is not one of" in res.stderr


def test_the_verdict_walks_a_new_shape_in_order():
    m = make_membrane()
    # phi_out so high that the open-circuit leg c->d relaxes far below tension and breakdown
    r = TwoBattery.run(m, CycleSpec(lambda_m=4.0, phi_in_V=1000.0, lambda_min=2.5, phi_out_V=30000.0))
    v = verdict(r).violations()
    assert [(x.limit, x.kind, x.where) for x in v] == [("breakdown", "leg", "c->d"), ("tension", "leg", "c->d")]
    # where breakdown is first crossed: E = E_B on the open-circuit leg (to the sampling of the leg)
    lam = np.linspace(4.0, float(r.stretch["d"][0]), 200001)
    first = lam[np.argmax(m.true_field(lam, r.displacement["c"][0]) > m.breakdown.field(lam))]
    step = (4.0 - float(r.stretch["d"][0])) / 31
    assert first - step <= v[0].stretch <= first


def test_design_replace_and_parameters():
    d = Design.load()
    assert d.replace(phi_in="2 kV").config.cycle.phi_in == pytest.approx(2000.0)
    assert d.replace(**{"material.mu.0": "30 kPa"}).config.material.parameters["mu"] == [30000.0]
    with pytest.raises(Exception, match="cycle.phi_in: must be positive"):
        d.replace(phi_in="-1 kV")
    assert d.values() == Design.load().values()  # the original is untouched
    assert d.parameters()["geometry.L3"].unit == "m"


def test_mooney_rivlin_and_yeoh_configs_sweep_every_parameter(tmp_path):
    mr = write_seed_config(tmp_path, "mr", [
        ('model = "ogden"', 'model = "mooney_rivlin"'),
        ('mu = ["29.54 kPa"]              # lists of equal length, one entry per term\nalpha = [1.615]',
         'C10 = "10 kPa"\nC01 = "2 kPa"')])
    res = runner.invoke(app, ["sweep", "lambda_m", "-c", str(mr), "--steps", "3", "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["sweep", "material.C10", "--from", "5 kPa", "--to", "10 kPa", "--steps", "3",
                              "-c", str(mr), "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["points"][0]["material.C10"] == pytest.approx(5e3)
    yeoh = write_seed_config(tmp_path, "y", [
        ('model = "ogden"', 'model = "yeoh"'),
        ('mu = ["29.54 kPa"]              # lists of equal length, one entry per term\nalpha = [1.615]',
         'C1 = "10 kPa"\nC2 = "-0.1 kPa"\nC3 = "0.005 kPa"')])
    for p, lo, hi in (("C1", "8 kPa", "12 kPa"), ("C3", "0.001 kPa", "0.01 kPa")):
        res = runner.invoke(app, ["sweep", p, "--from", lo, "--to", hi, "--steps", "3", "-c", str(yeoh),
                                  "--json", "--no-plot"])
        assert res.exit_code == 0, res.output


def test_a_model_whose_planar_function_takes_no_second():
    """A model registered with its own planar function, one that does not take ``second`` (which second derivatives
    to compute), runs every mode as before: the core then gets them all."""
    from dataclasses import replace

    from degcli.core import limits
    from degcli.core.kinematics import PureShear, Uniaxial
    from degcli.core.legs import BoundaryLimits
    from degcli.core.materials import MODELS, Hyperelastic

    ogden = MODELS["ogden"]

    def planar(l1, l2, mu, alpha, order=2, energy=True):  # (no ``second``)
        return ogden.planar(l1, l2, mu, alpha, order=order, energy=energy)

    register_model(replace(ogden, name="ogden_own_planar", planar=planar))
    try:
        n = 5
        ref = make_membrane(n=n)
        mine = replace(ref, material=Hyperelastic("ogden_own_planar", ref.material.params))
        bounds = BoundaryLimits(np.full(n, 500.0), np.full(n, 1.2), np.full(n, 3000.0), np.full(n, False))
        lam = np.linspace(1.3, 4.5, 9)[:, None] * np.ones(n)
        for mode in (PureShear(2.0), Uniaxial()):
            got = limits.curves_sq(replace(mine, loading=mode), bounds, lam)
            want = limits.curves_sq(replace(ref, loading=mode), bounds, lam)
            assert np.allclose(got, want, rtol=1e-12, atol=0.0, equal_nan=True)
    finally:
        unregister_model("ogden_own_planar")


def test_a_shape_declared_from_the_vocabulary_in_a_test_runs_in_both_engines():
    """A new composition of the leg vocabulary is one class: charged to the edge of the allowable region at
    lambda_m, relaxed holding the true field of c, discharged at lambda_min. Registered here, it runs
    quasi-statically in every loading mode and in time (viscoelastic branches, leakage) on either engine,
    each closing its energy balance."""
    from degcli.core import engines
    from degcli.core.cycles import run_cycle, runs_in_time
    from degcli.core.cycles import vocabulary as V
    from degcli.core.cycles.primed import PrimedCycle

    @dataclass(frozen=True)
    class EdgeThenField(PrimedCycle):
        shape = "test_edge_then_field"
        description = "charged to the edge at lambda_m, relaxed at the true field of c"
        unused_inputs = frozenset({"phi_in", "phi_out"})
        prime_to = V.PRIME_TO_EDGE
        leg_kinds = (V.STRETCH, V.PRIME, V.RELAX_AT_FIELD, V.DISCHARGE)

    register_shape(EdgeThenField)
    root = Path(__file__).parents[1] / "configs"
    try:
        for loading in ("equibiaxial", "pure_shear", "uniaxial"):
            design = Design.load(root / "vhb4910.toml").replace(loading=loading)
            m, spec = design.batch(3, {"cycle.lambda_m": np.array([3.0, 4.0, 5.0])})
            r = run_cycle(m, spec, "test_edge_then_field")
            assert np.all(np.abs(r.balance_residual) < 1e-9) and np.all(r.harvested_J > 0), loading
            # charged to the edge: c is on the lowest limit curve (as the envelope's c is)
            env = run_cycle(m, spec, "envelope")
            np.testing.assert_allclose(r.displacement["c"], env.displacement["c"], rtol=1e-12)
        m, spec = Design.load(root / "vhb4910_viscoelastic.toml").batch(2, {"cycle.lambda_m": np.array([3.5, 4.5])})
        assert runs_in_time(m, spec)
        got = {}
        for name in engines.ENGINES:
            with engines.using(name):
                got[name] = run_cycle(m, spec, "test_edge_then_field")
                assert np.all(np.abs(got[name].balance_residual) < 1e-6), name
        first, *others = got.values()
        for other in others:
            np.testing.assert_allclose(other.harvested_J, first.harvested_J, rtol=1e-10)
    finally:
        unregister_shape("test_edge_then_field")
