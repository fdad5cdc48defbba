"""The `deg` command: tables, JSON, figures, exit status and start-up cost."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from degcli.cli.main import app

from conftest import write_seed_config

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()

JSON_KEYS = {"config", "material", "loading", "states", "d_prime_event", "energy_J", "energy_density",
             "balance_residual", "ideal_violations", "figures"}
STATE_KEYS = {"stretch", "charge_C", "voltage_V", "nominal_stress_Pa", "true_field_V_per_m", "breakdown_field_V_per_m",
              "transverse_stretch", "thickness_stretch", "transverse_stress_Pa"}
ENERGY_KEYS = {"stretch_work", "charging_stored", "charging_from_source", "relax_work_c_to_d",
               "mechanical_work_d_to_a", "electrical_out_d_to_a", "harvested", "harvested_ideal"}


def run_json(*args):
    res = runner.invoke(app, ["cycle", "run", *args, "--json"])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def test_json_document_has_the_contracted_keys():
    doc = run_json("--no-plot")
    assert JSON_KEYS <= set(doc)
    assert set(doc["states"]) == {"a", "b", "c", "d_prime", "d_ideal"}
    for row in doc["states"].values():
        assert set(row) == STATE_KEYS and all(isinstance(v, float) for v in row.values())
    assert set(doc["energy_J"]) == ENERGY_KEYS
    assert set(doc["energy_density"]) == {"J_per_m3", "J_per_g"}
    assert doc["config"] == "vhb4910" and doc["material"] == "VHB 4910"
    assert doc["states"]["c"]["charge_C"] == pytest.approx(19.8e-6, abs=5e-8)
    assert doc["d_prime_event"] == "tension"
    assert abs(doc["balance_residual"]) < 1e-9
    assert doc["figures"] == []


def test_table_and_json_agree():
    doc = run_json("--no-plot")
    res = runner.invoke(app, ["cycle", "run", "--no-plot"])
    assert res.exit_code == 0
    out = res.stdout
    e = doc["energy_J"]
    assert f"{e['harvested']:.6g}" in out
    assert f"{e['stretch_work']:.6g}" in out
    assert f"{doc['states']['d_prime']['stretch']:.4f}" in out
    assert f"{doc['states']['c']['charge_C'] * 1e6:.3f}" in out
    assert "tension lost" in out


def test_explicit_config_equals_bundled_default():
    a = run_json("--no-plot")
    b = run_json(str(ROOT / "configs" / "vhb4910.toml"), "--no-plot")
    assert a["energy_J"] == b["energy_J"]


def test_figures_are_written_where_told(tmp_path):
    doc = run_json("--out", str(tmp_path / "figs"), "--format", "svg")
    assert [Path(f).name for f in doc["figures"]] == ["stress_stretch.svg", "voltage_charge.svg"]
    for f in doc["figures"]:
        assert Path(f).stat().st_size > 1000
    assert not [p for p in (tmp_path / "figs").iterdir() if p.name.startswith(".")]  # no temporary left


def test_default_out_dir_is_per_config(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, ["cycle", "run"])
    assert res.exit_code == 0
    assert (tmp_path / "deg-out" / "vhb4910" / "stress_stretch.png").exists()
    assert "saved deg-out/vhb4910/voltage_charge.png" in res.stdout


def test_bad_config_exits_1_with_one_line(tmp_path):
    p = write_seed_config(tmp_path, "bad", [("lambda_m = 4.0", "lamda_m = 4.0")])
    res = runner.invoke(app, ["cycle", "run", str(p), "--no-plot"])
    assert res.exit_code == 1
    assert "did you mean lambda_m?" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert "Traceback" not in res.output


def test_out_that_is_a_file_is_refused_and_kept(tmp_path):
    f = tmp_path / "precious.txt"
    f.write_text("keep me")
    res = runner.invoke(app, ["cycle", "run", "--out", str(f)])
    assert res.exit_code == 1
    assert f.read_text() == "keep me"


def test_infeasible_design_is_reported(tmp_path):
    p = write_seed_config(tmp_path, "hot", [('phi_in = "1 kV"', 'phi_in = "20 kV"')])
    res = runner.invoke(app, ["cycle", "run", str(p), "--no-plot"])
    assert res.exit_code == 0
    assert "infeasible design" in res.stdout
    doc = run_json(str(p), "--no-plot")
    assert doc["infeasible"] is True


def test_fit_range_warning(tmp_path):
    p = write_seed_config(tmp_path, "far", [("lambda_m = 4.0", "lambda_m = 5.5")])
    res = runner.invoke(app, ["cycle", "run", str(p), "--no-plot"])
    assert res.exit_code == 0
    assert "breakdown fit holds only over [1, 5]" in res.stderr


def test_help_imports_neither_matplotlib_nor_scipy():
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "degcli", "--help"],
                          capture_output=True, text=True, check=True)
    assert "cycle" in proc.stdout
    imported = {line.split("|")[-1].strip().split(".")[0] for line in proc.stderr.splitlines() if "|" in line}
    assert "matplotlib" not in imported and "scipy" not in imported


def test_a_second_start_imports_neither_pint_scipy_dask_nor_matplotlib(tmp_path):
    # the first start fills the unit cache (pint computes each unit's SI factor); later ones read it
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path)}
    cmd = [sys.executable, "-X", "importtime", "-m", "degcli", "cycle", "run", "--no-plot"]
    first = subprocess.run(cmd, capture_output=True, text=True, check=True, env=env)
    second = subprocess.run(cmd, capture_output=True, text=True, check=True, env=env)
    assert "harvested" in second.stdout and second.stdout == first.stdout

    def imported(proc):
        return {line.split("|")[-1].strip().split(".")[0] for line in proc.stderr.splitlines() if "|" in line}

    assert "pint" in imported(first)
    assert not imported(second) & {"pint", "scipy", "dask", "matplotlib", "pandas", "pyarrow", "xarray"}


def test_no_plot_never_imports_matplotlib_nor_an_elastic_run_the_compiler():
    code = ("import sys; from typer.testing import CliRunner; from degcli.cli.main import app; "
            "r = CliRunner().invoke(app, ['cycle', 'run', '--no-plot', '--json']); assert r.exit_code == 0, r.output; "
            "h = CliRunner().invoke(app, ['--help']); assert h.exit_code == 0; "
            "print('matplotlib' in sys.modules, 'numba' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.split() == ["False", "False"]


def test_brackets_in_names_paths_and_sources_are_shown_not_read_as_markup(tmp_path):
    cfg = tmp_path / "run[1].toml"
    cfg.write_text((ROOT / "configs" / "vhb4910.toml").read_text().replace('name = "VHB 4910"', 'name = "VHB [batch 7]"', 1))
    out = tmp_path / "figs[a]"
    res = runner.invoke(app, ["cycle", "run", str(cfg), "--out", str(out)])
    assert res.exit_code == 0, res.output
    text = " ".join(res.stdout.split())
    assert "run[1]: VHB [batch 7]" in text and f"saved {out / 'stress_stretch.png'}" in text
    listing = " ".join(runner.invoke(app, ["materials"]).stdout.replace("│", " ").split())
    assert "see [material.viscoelastic] and [material.leakage]" in listing


@pytest.mark.parametrize("argv, name", [
    (["fit", "tensile", "a.csv", "b.csv", "c.csv", "--mode", "uniaxial", "--mode", "biaxial", "--mode=planar"],
     "--mode"),
    (["optimize", "--vary", "phi_in", "--objective", "energy", "--objective", "power"], "--objective"),
    (["cycle", "run", "--format", "png", "--no-plot", "--format=svg"], "--format"),
])
def test_an_option_given_twice_is_refused_not_dropped(argv, name, capsys):
    """The parser keeps the last of a repeated option and drops the others without a word: refused, one line."""
    from degcli.cli import main as cli_main

    with pytest.raises(SystemExit) as exc:
        cli_main.main(argv)
    assert exc.value.code == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith(f"deg: error: {name} given")
    if name == "--mode":
        assert "FILE:CASE" in err


def test_options_that_repeat_by_design_still_repeat():
    from degcli.cli import main as cli_main

    cmd = cli_main.typer.main.get_command(cli_main.app)
    assert cli_main._repeated_option(cmd, ["optimize", "--vary", "phi_in", "--vary", "lambda_m"]) is None
    assert cli_main._repeated_option(cmd, ["cycle", "run", "--json", "--json"]) is None
    assert cli_main._repeated_option(cmd, ["cycle", "run", "--", "--format", "--format"]) is None


def test_the_tables_say_what_their_numbers_are():
    """The priming loss beside the harvest; the margins' two kinds of number; a tension ratio of 0 in words."""
    from degcli.core.verdict import Violation
    from degcli.present.report import violation_text

    out = runner.invoke(app, ["cycle", "run", "--no-plot"], terminal_width=100).stdout
    assert "draws Q phi and stores Q phi / 2: the other 0.009896 J" in " ".join(out.split())
    lim = runner.invoke(app, ["limits"], terminal_width=100).stdout
    assert "within the limit: a ratio above 1, the tension's s - s_min above 0" in lim
    v = Violation("tension", "leg", "c->d'", 2.0, 1e-5, -1.0)
    assert violation_text(v).endswith("slack there even with no charge)")
    assert "worst ratio 0.5" in violation_text(Violation("breakdown", "leg", "c->d'", 2.0, 1e-5, -0.5))


def test_version_and_shell_completion():
    import subprocess
    import sys

    import degcli

    out = subprocess.run([sys.executable, "-m", "degcli", "--version"], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == f"deg {degcli.__version__}"
    # typer's own switch: the shell is the option's value, not detected from the process tree (which differs
    # under coverage and xdist)
    out = subprocess.run([sys.executable, "-m", "degcli", "--show-completion", "bash"], capture_output=True, text=True,
                         env={**__import__("os").environ, "_TYPER_COMPLETE_TEST_DISABLE_SHELL_DETECTION": "1"})
    assert out.returncode == 0 and "_deg_completion" in out.stdout
