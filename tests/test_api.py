"""The public Python API: docs/api.md runs as written, and the API's documents equal the CLI's."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import degcli as deg
from degcli.cli.main import app
from degcli.core.materials import unregister_model

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def test_docs_api_examples_run(tmp_path, monkeypatch):
    text = (ROOT / "docs" / "api.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 5
    monkeypatch.chdir(ROOT)
    env = {"OUT": tmp_path}
    try:
        for block in blocks:
            exec(compile(block, "docs/api.md", "exec"), env)
    finally:
        unregister_model("toy")
    assert env["result"].harvested_J == pytest.approx(0.2195, abs=5e-5)
    for name in ("cycle.png", "region.png", "sweep.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_run_cycle_document_equals_the_cli():
    cli = json.loads(runner.invoke(app, ["cycle", "run", "--json", "--no-plot"]).stdout)
    assert deg.run_cycle(deg.load()).to_dict() == cli


def test_check_limits_document_equals_the_cli():
    cli = json.loads(runner.invoke(app, ["limits", "--json"]).stdout)
    assert json.loads(json.dumps(deg.check_limits(deg.load()).to_dict())) == cli
    res = runner.invoke(app, ["limits", "--dead-load", "2 N", "--json"])
    assert res.exit_code in (0, 3), res.output
    loaded = json.loads(json.dumps(deg.check_limits(deg.load(), dead_load="2 N").to_dict()))
    assert json.loads(res.stdout) == loaded and loaded != cli  # the pull-in under the load differs


def test_sweep_columns_equal_the_csv(tmp_path):
    out = tmp_path / "s.csv"
    runner.invoke(app, ["sweep", "lambda_m", "--from", "2", "--to", "4", "--steps", "5", "--csv", str(out), "--no-plot"])
    table = deg.sweep(deg.load(), "lambda_m", 2, 4, steps=5)
    header = out.read_text().splitlines()[0].split(",")
    assert header == list(table.columns)
    # the CSV holds every number at full precision (repr): the same floats
    assert table["energy_J.harvested"].tolist() == \
        [float(r.split(",")[header.index("energy_J.harvested")]) for r in out.read_text().splitlines()[1:]]


def test_figures_draw_into_a_given_ax_and_leave_matplotlib_alone():
    import matplotlib
    import matplotlib.pyplot as plt

    backend = matplotlib.get_backend()
    before = plt.get_fignums()
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.subplots()
    run = deg.run_cycle(deg.load())
    assert deg.figures.stress_stretch(run.result, ax=ax) is ax
    assert any(line.get_label() == "cycle" for line in ax.get_lines())
    deg.figures.voltage_charge(run.result)
    assert matplotlib.get_backend() == backend and plt.get_fignums() == before


def test_import_is_lazy():
    import subprocess
    import sys

    code = "import sys, degcli; print('numpy' in sys.modules, 'pydantic' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]


def test_to_pandas_when_pandas_is_there():
    pd = pytest.importorskip("pandas")
    table = deg.sweep(deg.load(), "phi_in", "0.5 kV", "2 kV", steps=4)
    df = table.to_pandas()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == list(table.columns) and len(df) == 4


def test_library_errors_name_the_calls_parameters_and_the_command_line_its_options():
    """A notebook user is told of the keyword they passed; the command line words the same error as its option."""
    import degcli as deg
    from degcli.cli.common import option
    from degcli.errors import ParameterError

    design = deg.load()
    with pytest.raises(ParameterError) as err:
        deg.optimize(design, vary=[("lambda_m", 3.0, 2.0)], margins=["breakdown=0.5"])
    assert str(err.value).startswith("vary: cycle.lambda_m: the lower bound") and "--" not in str(err.value)
    assert err.value.worded(option).startswith("--vary: cycle.lambda_m: the lower bound")
    with pytest.raises(ParameterError) as err:
        deg.optimize(design, vary="phi_in", margins=["breakdown=0.5"])
    assert str(err.value).startswith("margins: breakdown: need a ratio") and \
        err.value.worded(option).startswith("--min-margin: breakdown:")
    with pytest.raises(ParameterError) as err:
        deg.sweep(design, [("lambda_m", 2.0, 4.0, 3), ("phi_in", 1e3, 2e3, 1)])
    assert str(err.value).startswith("steps of axis 2: need at least 2") and \
        err.value.worded(option).startswith("--steps2: need at least 2")
    res = CliRunner().invoke(app, ["sweep", "lambda_m", "--and", "phi_in", "--steps2", "1"])
    assert res.exit_code == 1 and res.stderr.startswith("deg: error: --steps2: need at least 2")
    # an axis given as a spec, NAME=LOW..HIGH[:STEPS[:log]]: the message names that spec, not an option not given
    with pytest.raises(ParameterError) as err:
        deg.sweep(design, ["lambda_m=2..4:3", "phi_in=1 kV..2 kV:1"])
    assert str(err.value) == "param 'phi_in=1 kV..2 kV:1': need at least 2 points per axis, got 1"
    for args, says in [(["--sample", "10", "--seed", "-1"], "--seed: must be a whole number from 0 to"),
                       (["--seed", "3"], "--seed: sets how --sample draws its designs"),
                       (["--method", "sobol"], "--method: sets how --sample draws its designs"),
                       (["--log2"], "--from2/--to2/--steps2/--log2 need a second parameter"),
                       (["--and", "phi_in", "--steps2", "0"], "--steps2: need at least 2 points per axis, got 0"),
                       (["--and", "phi_in", "--steps2", "200000000"], "--steps2: 200000000 points are more than one"),
                       (["phi_in=1 kV..3 kV:100000", "L3=1 mm..2 mm:100000"],
                        "PARAM: the grid has 30000000000 designs, more than one sweep runs (100000000)")]:
        res = CliRunner().invoke(app, ["sweep", "lambda_m=2..4:3", "--no-plot", *args])
        assert res.exit_code == 1 and res.stderr.startswith(f"deg: error: {says}"), (args, res.stderr)
    for spec, says in [("phi_in=1 kV..2 kV:1", "need at least 2 points per axis, got 1"),
                       ("phi_in=1 kV..x:3", "'x' is not one number and one unit"),
                       ("phi_in=-1 kV..2 kV:3:log", "a logarithmic range needs positive ends")]:
        res = CliRunner().invoke(app, ["sweep", "lambda_m=2..4:3", spec, "--no-plot"])
        assert res.exit_code == 1 and res.stderr.startswith(f"deg: error: PARAM {spec!r}: {says}"), res.stderr


def _timeless(doc):
    doc = json.loads(json.dumps(doc))
    doc.pop("seconds", None)
    for p in doc.get("points", []):
        p.pop("seconds", None)
    return doc


def test_optimize_and_its_pareto_trace_are_their_api_results_documents(tmp_path):
    res = runner.invoke(app, ["optimize", "--vary", "phi_in", "--min-margin", "breakdown=1.2", "--json",
                              "--write", str(tmp_path / "best.toml")])
    assert res.exit_code == 0, res.output
    opt = deg.optimize(deg.load(), "phi_in", margins=["breakdown=1.2"], write=tmp_path / "again.toml")
    cli = _timeless(json.loads(res.stdout))
    assert cli.pop("written") == str(tmp_path / "best.toml")
    api = _timeless(opt.to_dict())
    assert api.pop("written") == str(tmp_path / "again.toml") and cli == api
    assert (tmp_path / "best.toml").read_text() == (tmp_path / "again.toml").read_text()
    res = runner.invoke(app, ["optimize", "--vary", "phi_in", "--pareto", "breakdown=1..1.5", "--steps", "2",
                              "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    trace = deg.pareto(deg.load(), "phi_in", "breakdown=1..1.5", steps=2)
    assert _timeless(json.loads(res.stdout)) == _timeless(trace.to_dict())
    assert [r["margin"] for r in trace.rows()] == [1.0, 1.5] and trace.feasible


def test_sweep_compare_and_uq_commands_json_are_their_api_results_documents():
    """The command prints what the API returns: the same document, key for key."""
    res = runner.invoke(app, ["sweep", "lambda_m=2..5:7", "phi_in=0.5 kV..6 kV:5", "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    table = deg.sweep(deg.load(), [("lambda_m", 2.0, 5.0, 7), ("phi_in", "0.5 kV", "6 kV", 5)])
    assert json.loads(res.stdout) == json.loads(json.dumps(table.to_dict()))
    res = runner.invoke(app, ["sweep", "lambda_m=2..5", "phi_in=0.5 kV..6 kV", "--sample", "16", "--method", "sobol",
                              "--json", "--no-plot"])
    sample = deg.sweep(deg.load(), [("lambda_m", 2.0, 5.0), ("phi_in", "0.5 kV", "6 kV")], sample=16,
                       method="sobol")
    assert json.loads(res.stdout) == json.loads(json.dumps(sample.to_dict()))
    assert json.loads(res.stdout)["sample"] == {"method": "sobol", "seed": 0, "designs": 16}
    res = runner.invoke(app, ["cycle", "compare", "--json", "--no-plot"])
    assert res.exit_code == 0 and json.loads(res.stdout) == json.loads(json.dumps(deg.compare(deg.load()).to_dict()))
    uncertain = str(Path(__file__).resolve().parents[1] / "configs" / "vhb4910_uncertain.toml")
    res = runner.invoke(app, ["uq", uncertain, "--samples", "64", "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    doc = json.loads(json.dumps(deg.uq(deg.load(uncertain), samples=64).to_dict()))
    for d in (doc, json.loads(res.stdout)):
        d.pop("seconds", None)
    assert json.loads(res.stdout) | {"seconds": None} == doc | {"seconds": None}


def test_a_parameter_error_keeps_both_wordings_across_processes_and_later_changes():
    """A message is made once: what it read then stays, and a worker's error (pickled back by dask) still words
    its parameters as the command line's options."""
    import pickle

    from degcli.cli.common import option
    from degcli.errors import ParameterError

    state = {"n": 1}
    err = ParameterError(lambda p: f"{p('steps2')}: need at least 2 points, got {state['n']}")
    state["n"] = 5
    back = pickle.loads(pickle.dumps(err))
    assert isinstance(back, ParameterError) and str(back) == str(err) == "steps of axis 2: need at least 2 points, got 1"
    assert back.worded(option) == err.worded(option) == "--steps2: need at least 2 points, got 1"


def test_the_bundled_materials_and_models_through_the_api():
    import tomllib

    import degcli as deg

    sets = deg.materials()
    assert {"preset", "name", "model"} <= set(sets[0])
    first = sets[0]["preset"]
    assert tomllib.loads(deg.material_toml(first))["material"]["model"] == sets[0]["model"]
    assert "ogden" in deg.material_models()
    with pytest.raises(deg.ConfigError, match="no-such-film"):
        deg.material_toml("no-such-film")
    listed = runner.invoke(app, ["materials"])
    assert listed.exit_code == 0 and all(s["preset"] in listed.stdout for s in sets)


def test_dead_load_is_the_pull_in_of_deg_limits():
    import degcli as deg

    p = deg.dead_load(deg.load(), "2 N")
    doc = json.loads(runner.invoke(app, ["limits", "--dead-load", "2 N", "--json"]).stdout)["pull_in"]
    assert p.stretch == doc["stretch"] and p.voltage_V == doc["voltage_V"] and p.dead_stress_Pa == doc["dead_load_Pa"]
    held = deg.dead_load(Path(__file__).resolve().parents[1] / "configs" / "diaphragm.toml", "500 Pa")
    assert held.pressure_Pa == 500.0 and held.stretch > held.start_stretch
    # a bad load is named as this function's own keyword, whichever way deg limits takes it
    for design, load in ((deg.load(), "2"), (deg.load(), "-1 N"),
                         (Path(__file__).resolve().parents[1] / "configs" / "diaphragm.toml", "2 N")):
        with pytest.raises(deg.ParameterError) as err:
            deg.dead_load(design, load)
        assert str(err.value).startswith("load: "), str(err.value)


def test_a_designs_batch_is_built_once_and_read_only():
    design = deg.load(Path(__file__).parents[1] / "configs" / "vhb4910_viscoelastic.toml")
    membrane, spec = design.batch()
    assert design.batch() == (membrane, spec) and design.batch()[0] is membrane
    with pytest.raises(ValueError):  # every run of the design shares it: a caller cannot change another's
        membrane.L3_m[...] = 2e-3
    with pytest.raises(ValueError):
        membrane.material.params["mu"][...] = 1.0
    assert design.batch(2)[0].L3_m.shape == (2,) and design.batch(1, {"geometry.L3": np.array([2e-3])})[0] is not membrane
    first, again = deg.run_cycle(design), deg.run_cycle(design)
    assert first.result.harvested_J == again.result.harvested_J


def test_the_first_cycle_run_with_the_steady_one_is_the_one_run_alone():
    from dataclasses import replace

    run = deg.run_cycle(Path(__file__).parents[1] / "configs" / "vhb4910_viscoelastic.toml").result
    assert "_first_of" in run.__dict__  # (run as one batch with the steady cycle, split off when first read)
    together = run.first_cycle
    assert "_first_of" not in run.__dict__ and run.first_cycle is together
    alone = replace(run).first_cycle  # (a copy keeps nothing: its first cycle is run on its own)
    for key in ("harvested_J", "viscous_J", "leakage_J", "stored_change_J"):
        assert getattr(together, key) == pytest.approx(getattr(alone, key), rel=1e-10, abs=1e-15)
    assert together.first_cycle is together and together.stretch.keys() == run.stretch.keys()
