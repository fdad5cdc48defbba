"""`deg optimize`: the optimum against the envelope and a brute-force sweep, margins, Pareto traces, the
written config, and every bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import degcli as deg
from conftest import write_seed_config
from degcli.cli.main import app
from degcli.design import Design
from degcli.optimization import Problem, _polish, optimize, parse_margin, parse_variable, with_margins
from degcli.sweeps import best_index, make_axis, run_sweep

runner = CliRunner()
SEED_ENVELOPE_J = 0.4617156755


def _doc(res):
    return json.loads(res.stdout, parse_constant=lambda c: pytest.fail(f"non-strict JSON: {c}"))


@pytest.fixture(scope="module")
def seed():
    return deg.load()


@pytest.fixture(scope="module")
def phi_in_and_lambda_m(seed):
    """The search over phi_in and lambda_m in 1.5..5 with the default seed (0), run once for the tests that
    read it: the one that repeats it (deterministic) and the one that asks whether its optimum is unique."""
    return deg.optimize(seed, ["phi_in", ("lambda_m", 1.5, 5.0)])


def test_varying_phi_in_reaches_the_envelope(seed):
    opt = deg.optimize(seed, "phi_in")
    assert opt.feasible
    assert opt.fraction_of_envelope >= 0.999
    assert opt.objective == pytest.approx(SEED_ENVELOPE_J, rel=1e-3)
    # the optimum loads the film to the tension limit at lambda_m: the largest phi_in of the window
    window = deg.check_limits(seed).window
    assert opt.best["cycle.phi_in"] == pytest.approx(window.phi_in_max_tension_V, rel=1e-4)
    assert "tension" in opt.binding


def test_two_parameters_beat_a_dense_sweep_of_the_same_box(seed):
    variables = [parse_variable(seed, "phi_in"), parse_variable(seed, "lambda_m=1.5..5")]
    opt = optimize(Problem(seed, variables), seed=0)
    axes = [make_axis(seed, "phi_in", variables[0].lower, variables[0].upper, steps=200),
            make_axis(seed, "lambda_m", 1.5, 5.0, steps=200)]
    cols = run_sweep(seed, axes)
    best = float(cols["energy_J.harvested"][best_index(cols)])
    assert opt.feasible and opt.objective >= best * (1 - 1e-4)
    assert opt.best["cycle.lambda_m"] == pytest.approx(5.0)
    assert "cycle.lambda_m at its upper bound" in opt.binding


def test_an_optimum_on_a_limit_that_curves_across_the_axes(seed):
    # constant charge from a prestretch: tension at d binds along a curve phi_in(lambda_m) across the box,
    # on which the harvest still rises towards the corner at the lowest phi_in; a compass search alone
    # stalls on the curve 0.2 % short of it
    design = seed.replace(shape="constant_charge", lambda_min=2.0)
    variables = [parse_variable(design, "phi_in"), parse_variable(design, "lambda_m=2.5..8")]
    opt = optimize(Problem(design, variables), seed=0)
    assert opt.feasible and "tension" in opt.binding and "cycle.phi_in at its lower bound" in opt.binding
    cols = run_sweep(design, [make_axis(design, "phi_in", variables[0].lower, variables[0].upper, steps=200),
                              make_axis(design, "lambda_m", 2.5, 8.0, steps=200)])
    assert opt.objective >= float(cols["energy_J.harvested"][best_index(cols)])
    # bound from above, independently: at the lowest phi_in the harvest rises with lambda_m up to the tension
    # curve, so the optimum lies between the last design within limits and the first beyond, on a fine scan
    lo_phi = variables[0].lower
    scan = run_sweep(design.replace(phi_in=lo_phi), [make_axis(design, "lambda_m", 2.5, 8.0, steps=4001)])
    ok = scan["within_limits"]
    last = int(np.flatnonzero(ok)[-1])
    assert not ok[last + 1:].any()  # one edge along the scan
    assert float(scan["energy_J.harvested"][last]) <= opt.objective <= float(scan["energy_J.harvested"][last + 1])
    assert opt.objective == pytest.approx(0.0692469136, rel=1e-8)


def test_the_polish_closes_in_on_an_optimum_on_the_edge_of_the_limits():
    # the objective rises up to a limit at u = 0.7 + 1e-4 pi and stops there (outside: a large penalty)
    edge = 0.7 + 1e-4 * np.pi
    rounds = {}
    for scales, ftol in ((4, 0.0), (12, 0.0), (12, 1e-9)):
        batches = []

        def f(U):
            u = np.asarray(U, float)[0]
            batches.append(u.size)
            return np.where(u <= edge, -u, 10.0 + u)

        u, fu = _polish(f, np.array([0.69]), -0.69, smallest=1e-9, scales=scales, ftol=ftol)
        assert u[0] <= edge and fu == -u[0]
        assert edge - u[0] < (1e-9 if ftol == 0 else 1e-8 * edge)  # a round gaining under ftol ends the refining
        assert set(batches) == {2 * scales}
        rounds[scales, ftol] = len(batches)
    # twelve scales per poll take fewer rounds (batches) than four, and fewer still with a gain tolerance
    assert rounds[4, 0.0] > rounds[12, 0.0] > rounds[12, 1e-9]


def test_the_search_is_deterministic_for_a_seed(seed, phi_in_and_lambda_m):
    a = phi_in_and_lambda_m  # the default seed, 0, computed once for this module (maybe in another test)
    b = deg.optimize(seed, ["phi_in", ("lambda_m", 1.5, 5.0)], seed=0)
    assert a.best == b.best and a.objective == b.objective and a.evaluations == b.evaluations


def test_a_breakdown_margin_is_the_envelope_with_the_safety_factor(seed):
    opt = deg.optimize(seed, "phi_in", margins=["breakdown=1.2"])
    assert opt.feasible
    tight = deg.run_cycle(seed.replace(breakdown_safety=1.2, shape="envelope"))
    assert opt.objective == pytest.approx(tight.harvested_J, rel=1e-4)
    assert opt.objective < SEED_ENVELOPE_J
    assert any(b.startswith("breakdown (margin 1.2)") for b in opt.binding)
    assert opt.design.config.cycle.breakdown_safety == pytest.approx(1.2)


def test_a_tension_margin_needs_a_prestretched_film(seed):
    opt = deg.optimize(seed, "phi_in", margins=[("tension", "2 kPa")])
    assert not opt.feasible  # the relaxed film at stretch 1 pulls with 0 kPa
    opt = deg.optimize(seed, ["phi_in", ("lambda_min", 1.0, 1.5)], margins=[("tension", "2 kPa")])
    assert opt.feasible and opt.best["cycle.lambda_min"] > 1.0
    lam = opt.best["cycle.lambda_min"]
    s = float(opt.run.result.membrane.material.stress(lam)[0])
    assert s >= 2e3 * (1 - 1e-6)


@pytest.mark.parametrize("objective", ["per_volume", "per_mass"])
def test_objectives_per_volume_and_mass(tmp_path, objective):
    cfg = write_seed_config(tmp_path, "dense", [("# density = ", "density = ")]) if objective == "per_mass" else None
    design = deg.load(cfg)
    if objective == "per_mass" and design.config.material.density is None:
        pytest.skip("the seed config has no density line to enable")
    opt = deg.optimize(design, "phi_in", objective=objective)
    r = opt.run.result
    value = r.harvested_J_per_m3[0] if objective == "per_volume" else r.harvested_J_per_g[0]
    assert opt.objective == pytest.approx(value)


def test_optimising_another_shape(seed):
    opt = deg.optimize(seed, ("lambda_min", 1.05, 1.5), shape="constant_voltage")
    assert opt.design.shape == "constant_voltage"
    assert opt.feasible


# --- command line -------------------------------------------------------------------------------

def test_cli_json_document():
    res = runner.invoke(app, ["optimize", "--vary", "phi_in", "--json"])
    assert res.exit_code == 0, res.output
    doc = _doc(res)
    for key in ("best", "objective", "energy_J", "fraction_of_envelope", "within_limits", "binding",
                "evaluations", "seconds"):
        assert key in doc
    assert list(doc["best"]) == ["cycle.phi_in"]
    assert doc["within_limits"] and doc["fraction_of_envelope"] >= 0.999
    assert doc["energy_J"]["harvested"] == pytest.approx(doc["objective"])
    assert doc["evaluations"] > 0 and doc["seconds"] > 0
    from rich.console import Console

    from degcli.present.tables import optimum_table

    variables = [parse_variable(deg.load(), "phi_in")]
    for in_time, label in ((False, "envelope over the same stretches "), (True, "(infinitely slow)")):
        con = Console(record=True, width=120)
        con.print(optimum_table(doc, variables, in_time))
        assert label in con.export_text()


def test_cli_infeasible_exits_3(tmp_path):
    res = runner.invoke(app, ["optimize", "--vary", "phi_in", "--min-margin", "tension=2kPa",
                              "--write", str(tmp_path / "best.toml")])
    assert res.exit_code == 3
    assert "infeasible" in res.stdout and "prestretch" in res.stdout
    assert not (tmp_path / "best.toml").exists()
    res = runner.invoke(app, ["optimize", "--vary", "phi_in", "--min-margin", "tension=2kPa", "--json"])
    assert res.exit_code == 3 and _doc(res)["within_limits"] is False


def test_cli_write_keeps_comments_and_backs_up(tmp_path):
    cfg = write_seed_config(tmp_path, "mine", [])
    before = cfg.read_text()
    res = runner.invoke(app, ["optimize", str(cfg), "--vary", "phi_in", "--min-margin", "breakdown=1.1",
                              "--write", str(cfg)])
    assert res.exit_code == 0, res.output
    after = cfg.read_text()
    assert (tmp_path / "mine.toml.bak").read_text() == before
    assert "# priming voltage" in after and "breakdown_safety = 1.1" in after
    design = deg.load(cfg)
    assert deg.check_limits(design).within_limits
    assert deg.run_cycle(design).result.fraction_of_envelope[0] > 0.999
    # a new file starts from the config it optimised
    res = runner.invoke(app, ["optimize", str(cfg), "--vary", "lambda_m=2..4", "--write", str(tmp_path / "new.toml")])
    assert res.exit_code == 0, res.output
    assert "# priming voltage" in (tmp_path / "new.toml").read_text()


def test_cli_pareto_table_csv_and_figure(tmp_path):
    res = runner.invoke(app, ["optimize", "--vary", "phi_in", "--pareto", "breakdown=1..2", "--steps", "3",
                              "--csv", str(tmp_path / "p.csv"), "--out", str(tmp_path), "--json"])
    assert res.exit_code == 0, res.output
    doc = _doc(res)
    obj = [p["objective"] for p in doc["points"]]
    assert [p["margin"] for p in doc["points"]] == [1.0, 1.5, 2.0]
    assert obj[0] == pytest.approx(SEED_ENVELOPE_J, rel=1e-3) and obj[0] > obj[1] > obj[2]
    lines = (tmp_path / "p.csv").read_text().splitlines()
    assert lines[0].startswith("margin,objective") and len(lines) == 4
    assert (tmp_path / "pareto_breakdown.png").exists()


def test_pareto_figure_content():
    import matplotlib

    matplotlib.use("Agg")
    from degcli.present.optimize_figures import pareto_figure

    fig = pareto_figure("breakdown", "", [1, 1.5, 2], [0.4, 0.3, None], "energy per cycle [J]")
    ax = fig.axes[0]
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels == ["best within the limits", "infeasible"]
    assert list(ax.get_lines()[0].get_xdata()) == [1, 1.5]
    assert "breakdown margin" in ax.get_xlabel() and ax.get_ylabel() == "energy per cycle [J]"


@pytest.mark.parametrize("args, message", [
    ([], "--vary: give at least one parameter to vary"),
    (["--vary", "phi_inn"], "--vary: unknown parameter 'phi_inn' (did you mean phi_in?)"),
    (["--vary", "lambda_m=1.5"], "--vary: lambda_m='1.5': give a range LOW..HIGH"),
    (["--vary", "lambda_m=5..1.5"], "--vary: cycle.lambda_m: the lower bound must be below the upper"),
    (["--vary", "lambda_m=0.5..5"], "--vary bounds leave the valid designs at cycle.lambda_m = 0.5"),
    (["--vary", "L3=1 kV..2 kV"], "--vary: '1 kV' is not a length (for geometry.L3)"),
    (["--vary", "phi_in", "--vary", "phi_in"], "--vary: cycle.phi_in is given twice"),
    (["--vary", "phi_in", "--min-margin", "voltage=2"], "--min-margin: 'voltage' is not a limit with a margin"),
    (["--vary", "phi_in", "--min-margin", "breakdown=0.5"], "--min-margin: breakdown: need a ratio of at least 1"),
    (["--vary", "phi_in", "--min-margin", "breakdown=nan"], "--min-margin: breakdown: 'nan' is not a finite number"),
    (["--vary", "phi_in", "--min-margin", "tension=2 kV"], "--min-margin: tension: '2 kV' is not a pressure"),
    (["--vary", "phi_in", "--min-margin", "rupture=1.1"], "--min-margin: rupture: the material gives no rupture_stretch"),
    (["--vary", "phi_in", "--objective", "watts"], "--objective: 'watts' is not one of harvested, per_volume, per_mass, power, efficiency"),
    (["--vary", "phi_in", "--objective", "per_mass"], "--objective per_mass: the config gives no material.density"),
    (["--vary", "phi_in", "--pareto", "breakdown=2..1"], "--pareto: breakdown=2..1: the range is empty"),
    (["--vary", "phi_in", "--pareto", "breakdown=1..1"], "--pareto: breakdown=1..1: the range is empty"),
    (["--vary", "phi_in", "--pareto", "charge=1..2"], "--pareto: 'charge' is not a limit with a margin"),
    (["--vary", "phi_in", "--pareto", "breakdown=1..2", "--steps", "1"], "--steps: need at least 2 margin values"),
    (["--vary", "phi_in", "--shape", "triangle"], "--shape: cycle.shape: 'triangle' is not one of"),
    (["--vary", "phi_in", "--shape", "envelope"], "--vary: the envelope cycle does not use cycle.phi_in"),
    (["--vary", "phi_in", "--csv", "x.csv"], "--csv: writes the --pareto table; give --pareto"),
    (["--vary", "=1..2"], "--vary: '=1..2': no parameter named"),
    (["--vary", "phi_in", "--min-margin", "breakdown"], "--min-margin: 'breakdown': give LIMIT=VALUE"),
    (["--vary", "phi_in", "--min-margin", "tension= "], "--min-margin: 'tension= ': give LIMIT=VALUE"),
    (["--vary", "phi_in", "--pareto", "breakdown"], "--pareto: 'breakdown': give LIMIT=LOW..HIGH"),
    (["--vary", "phi_in", "--objective", "power"], "--objective power: the config gives no [cycle.timing]"),
    (["--vary", "phi_in", "--objective", "efficiency"], "--objective efficiency: the config gives no [cycle.timing]"),
    (["--vary", "phi_in", "--min-margin", "breakdown=1.2", "--min-margin", "breakdown=1.3"],
     "--min-margin: breakdown is given twice"),
])
def test_bad_input_is_one_line_exit_1_nothing_written(tmp_path, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, ["optimize", *args, "--write", "best.toml"] if "--pareto" not in args
                        else ["optimize", *args])
    assert res.exit_code == 1, res.output
    err = res.stderr.strip()
    assert err.count("\n") == 0 and err.startswith("deg: error: ")
    assert message in err, err
    assert list(tmp_path.iterdir()) == []


def test_write_cannot_combine_with_pareto(tmp_path):
    res = runner.invoke(app, ["optimize", "--vary", "phi_in", "--pareto", "breakdown=1..2",
                              "--write", str(tmp_path / "b.toml")])
    assert res.exit_code == 1 and "--write: saves one optimum" in res.stderr


def test_margins_parse_with_units():
    assert parse_margin("tension=2kPa").value == 2000.0
    assert parse_margin(("breakdown", 1.5)).value == 1.5
    d = with_margins(deg.load(), [parse_margin("breakdown=1.5"), parse_margin("tension=1 kPa")])
    assert d.config.cycle.breakdown_safety == 1.5 and d.config.cycle.min_stress == 1000.0


@pytest.mark.parametrize("shape", ["constant_charge", "constant_voltage"])
def test_a_written_optimum_on_a_boundary_reads_back_within_limits(tmp_path, shape):
    cfg = write_seed_config(tmp_path, "pre", [("lambda_min = 1.0", "lambda_min = 1.2")])
    out = tmp_path / "o.toml"
    res = runner.invoke(app, ["optimize", str(cfg), "--shape", shape, "--vary", "phi_in", "--vary", "lambda_m=2..5",
                              "--min-margin", "breakdown=1.2", "--write", str(out)])
    assert res.exit_code == 0, res.output
    assert f'shape = "{shape}"' in out.read_text()
    res = runner.invoke(app, ["limits", str(out)])
    assert res.exit_code == 0, res.output


@pytest.mark.parametrize("args, message", [
    (["--vary", "breakdown_safety=1..3", "--min-margin", "breakdown=2"],
     "--min-margin: breakdown: cycle.breakdown_safety is also varied"),
    (["--vary", "min_stress=0 kPa..2 kPa", "--min-margin", "tension=5 kPa"],
     "--min-margin: tension: cycle.min_stress is also varied"),
    (["--vary", "phi_in", "--seed", "-1"], "--seed: must be a whole number from 0 to 4294967295"),
    (["--vary", "phi_in", "--seed", "99999999999"], "--seed: must be a whole number from 0 to 4294967295"),
])
def test_more_bad_input(args, message):
    res = runner.invoke(app, ["optimize", *args])
    assert res.exit_code == 1, res.output
    assert message in res.stderr and res.stderr.count("\n") == 1


def test_the_default_priming_range_follows_the_other_varied_parameters():
    """phi_in's default range is the operating window; varied with L3 up to 2 mm it must cover the window of
    the thickest film too (the window grows with L3), else the optimum sits on an artificial bound."""
    from degcli.optimization import parse_variables

    design = Design.load()
    alone = parse_variables(design, ["phi_in"])[0]
    both = parse_variables(design, ["phi_in", "L3=0.2 mm..2 mm"])[0]
    assert both.upper == pytest.approx(2.0 * alone.upper, rel=1e-6)  # the window is proportional to L3
    assert both.lower == pytest.approx(0.2 * alone.lower, rel=1e-6)
    opt = deg.optimize(design, ["phi_in", ("lambda_m", 1.5, 5.0), ("L3", "0.2 mm", "2 mm")])
    assert not any(b.startswith("cycle.phi_in at") for b in opt.binding)


def test_a_family_of_optima_is_reported_not_written_as_one_point(tmp_path, phi_in_and_lambda_m):
    """The energy per volume depends on the field phi_in / L3 alone: every design along it is an optimum.
    Two searches find two of them; deg says the optimum is not unique and writes none."""
    design = Design.load()
    opt = deg.optimize(design, ["phi_in", "L3"], objective="per_volume")
    assert not opt.unique
    a, b = opt.best, opt.alternative
    assert a["cycle.phi_in"] / a["geometry.L3"] == pytest.approx(b["cycle.phi_in"] / b["geometry.L3"], rel=1e-3)
    assert abs(a["geometry.L3"] - b["geometry.L3"]) > 1e-5
    doc = opt.to_dict()
    assert doc["unique"] is False and set(doc["alternative"]) == {"cycle.phi_in", "geometry.L3"}
    out = tmp_path / "best.toml"
    res = runner.invoke(app, ["optimize", "--objective", "per_volume", "--vary", "phi_in", "--vary", "L3",
                              "--write", str(out)])
    assert res.exit_code == 0 and "not unique" in res.stdout and not out.exists()
    assert "nothing written" in res.stderr
    assert phi_in_and_lambda_m.unique  # deg.optimize(design, ["phi_in", ("lambda_m", 1.5, 5.0)]), shared


def test_a_pareto_csv_is_refused_after_the_arguments_are_checked(tmp_path):
    import degcli as deg
    from degcli.errors import OutputExists

    csv_path = tmp_path / "p.csv"
    csv_path.write_text("keep me")
    bad = runner.invoke(app, ["optimize", "--vary", "nope", "--pareto", "breakdown=1..2", "--steps", "2",
                              "--csv", str(csv_path), "--no-plot"])
    assert bad.exit_code == 1 and "--vary" in bad.stderr and "exists" not in bad.stderr, bad.stderr
    taken = runner.invoke(app, ["optimize", "--vary", "phi_in", "--pareto", "breakdown=1..2", "--steps", "2",
                                "--csv", str(csv_path), "--no-plot"])
    assert taken.exit_code == 1 and "--csv: " in taken.stderr and "--force" in taken.stderr
    assert csv_path.read_text() == "keep me"
    with pytest.raises(OutputExists, match="^csv: .* exists; pass force"):
        deg.pareto(deg.load(), ["phi_in"], "breakdown=1..2", steps=2, csv=csv_path)
    trace = deg.pareto(deg.load(), ["phi_in"], "breakdown=1..2", steps=2, csv=csv_path, force=True)
    assert len(csv_path.read_text().splitlines()) == 1 + len(trace.rows())
