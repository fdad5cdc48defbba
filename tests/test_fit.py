"""deg fit: parameter recovery on synthetic data, writing configs in place, and bad data."""

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from degcli.cli.main import app
from degcli.core.materials import Hyperelastic
from degcli.fit.dielectric import fit_breakdown, fit_permittivity
from degcli.fit.tensile import fit_tensile

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "configs" / "data"
runner = CliRunner()

SEED = {"mu": [29.54e3], "alpha": [1.615]}


def synthetic(model, params, lam, noise, seed, case="uniaxial"):
    m = Hyperelastic(model, {k: np.asarray(v, float) for k, v in params.items()})
    P = m.stress(lam, case)
    return P * (1 + noise * np.random.default_rng(seed).standard_normal(lam.size))


def within(fit, truth, names):
    for name in names:
        base, _, k = name.partition(".")
        got = fit.parameters[base][int(k)] if k else fit.parameters[base]
        err = fit.stderr[base][int(k)] if k else fit.stderr[base]
        true = truth[base][int(k)] if k else truth[base]
        assert abs(got - true) <= 3 * err, (name, got, true, err)
        assert abs(got - true) <= 0.05 * abs(true), (name, got, true)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_seed_ogden_recovered_from_noisy_uniaxial_data(seed):
    lam = np.linspace(1.1, 5.0, 30)
    fit = fit_tensile(lam, synthetic("ogden", SEED, lam, 0.02, seed), "ogden", 1, "uniaxial", relative=True)
    within(fit, SEED, ["mu.0", "alpha.0"])
    assert fit.r2 > 0.99 and not fit.warnings


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gent_recovered_from_noisy_uniaxial_data(seed):
    truth = {"mu": 2.5e4, "Jlim": 60.0}
    lam = np.linspace(1.1, 5.0, 30)
    fit = fit_tensile(lam, synthetic("gent", truth, lam, 0.02, seed), "gent", 1, "uniaxial", relative=True)
    within(fit, truth, ["mu", "Jlim"])


def test_two_term_ogden_first_term_recovered_second_flagged():
    # a soft term and a stiffening one. Uniaxial data cannot tell a (1 Pa, 8) second term from a
    # (-1 Pa, -16) one (lam^(-alpha/2 - 1) stiffens too), so only the first term is determined;
    # whichever second term is found, the curve is the true one within the noise
    truth = {"mu": [25e3, 1.0], "alpha": [1.3, 8.0]}
    lam = np.linspace(1.1, 6.0, 30)
    fit = fit_tensile(lam, synthetic("ogden", truth, lam, 0.02, 1), "ogden", 2, "uniaxial", relative=True)
    within(fit, truth, ["mu.0", "alpha.0"])
    exact = synthetic("ogden", truth, lam, 0.0, 0)
    assert np.max(np.abs(fit.predict(lam) / exact - 1)) < 0.03


@pytest.mark.parametrize("model, truth, terms", [
    ("ogden", SEED, 1),
    ("ogden", {"mu": [25e3, 1.0], "alpha": [1.3, 8.0]}, 2),
    ("gent", {"mu": 2.5e4, "Jlim": 60.0}, 1),
    ("neo_hookean", {"mu": 2.2e4}, 1),
    ("mooney_rivlin", {"C10": 1e4, "C01": 2e3}, 1),
    ("yeoh", {"C1": 1e4, "C2": -50.0, "C3": 2.0}, 1),
    ("arruda_boyce", {"mu": 1.2e4, "lambda_lock": 4.0}, 1),
])
@pytest.mark.parametrize("case", ["uniaxial", "planar", "biaxial"])
def test_noiseless_data_recovered_to_1e_6(model, truth, terms, case):
    if terms == 2 and case != "uniaxial":
        pytest.skip("one load case is enough for the slow two-term fit")
    if model == "mooney_rivlin" and case == "planar":
        pytest.skip("in pure shear I1 = I2: only C10 + C01 is determined (see the rank test)")
    lam = np.linspace(1.1, 5.0 if model != "gent" or case == "uniaxial" else 3.5, 30)
    fit = fit_tensile(lam, synthetic(model, truth, lam, 0.0, 0, case), model, terms, case)
    for name, v in truth.items():
        got = np.atleast_1d(fit.parameters[name])
        if model == "ogden" and case == "planar":  # pure shear cannot tell (mu, alpha) from (-mu, -alpha)
            got = np.abs(got)
            assert any("cannot tell" in w for w in fit.warnings)
        assert np.allclose(got, np.atleast_1d(v), rtol=1e-6, atol=0), (name, got, v)


def test_mooney_rivlin_in_pure_shear_is_flagged_as_undetermined():
    lam = np.linspace(1.1, 5.0, 30)
    fit = fit_tensile(lam, synthetic("mooney_rivlin", {"C10": 1e4, "C01": 2e3}, lam, 0.0, 0, "planar"),
                      "mooney_rivlin", 1, "planar")
    assert fit.parameters["C10"] + fit.parameters["C01"] == pytest.approx(1.2e4, rel=1e-9)
    assert any("cannot determine C10, C01" in w for w in fit.warnings)
    assert fit.undetermined == ["C10", "C01"] and fit.stderr["C10"] == np.inf


def test_breakdown_and_permittivity_fits():
    lam = np.linspace(1.0, 5.0, 17)
    coeffs = np.array([-0.16667, 2.5257, 9.7024, 16.4]) * 1e6
    fit = fit_breakdown(lam, np.polyval(coeffs, lam), 3)
    assert np.allclose(fit.coefficients_V_per_m, coeffs, rtol=1e-9, atol=0)
    assert fit.stretch_range == (1.0, 5.0) and not fit.warnings
    falling = fit_breakdown(lam, 100e6 - 15e6 * lam, 1)
    assert any("decreases" in w for w in falling.warnings)
    negative = fit_breakdown(lam, 30e6 - 10e6 * lam, 1)
    assert any("not positive" in w for w in negative.warnings)
    C = 4.832e-11 * lam**4 * 1600e-6 / 1e-3
    p = fit_permittivity(C, 1600e-6, 1e-3, lam)
    assert p.permittivity_F_per_m == pytest.approx(4.832e-11, rel=1e-12)
    assert p.relative_permittivity == pytest.approx(4.832e-11 / 8.8541878128e-12)


def test_force_displacement_columns_give_the_same_fit(tmp_path):
    a = json.loads(runner.invoke(app, ["fit", "tensile", str(DATA / "synthetic_vhb4910_force.csv"), "--columns",
                                       "displacement_mm,force_N", "--gauge-length", "20 mm", "--width", "10 mm",
                                       "--thickness", "1 mm", "--relative", "--json"]).stdout)
    assert a["model"] == "ogden"
    assert a["parameters"]["mu"][0] == pytest.approx(29.54e3, rel=0.05)
    assert a["parameters"]["alpha"][0] == pytest.approx(1.615, rel=0.05)
    assert {"model", "parameters", "stderr", "r2", "rmse_Pa", "shear_modulus_Pa"} <= set(a)


def test_four_commands_from_raw_data_to_a_cycle(tmp_path):
    cfg = tmp_path / "film.toml"
    cmds = [
        ["fit", "tensile", str(DATA / "synthetic_vhb4910_uniaxial.csv"), "--model", "ogden", "--relative", "--write", str(cfg)],
        ["fit", "breakdown", str(DATA / "synthetic_vhb4910_breakdown.csv"), "--degree", "3", "--write", str(cfg)],
        ["fit", "permittivity", str(DATA / "synthetic_vhb4910_capacitance.csv"), "--area", "1600 mm^2",
         "--thickness", "1 mm", "--write", str(cfg)],
    ]
    for cmd in cmds:
        res = runner.invoke(app, cmd)
        assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["cycle", "run", str(cfg), "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    seed = json.loads(runner.invoke(app, ["cycle", "run", "--json", "--no-plot"]).stdout)
    # the fitted film is the seed's film, within the noise of its synthetic data
    assert doc["energy_J"]["harvested"] == pytest.approx(seed["energy_J"]["harvested"], rel=0.05)
    text = cfg.read_text()
    assert "# deg configuration" in text  # the template's comments are kept
    assert (tmp_path / "film.toml.bak").exists() and (tmp_path / "film.toml.bak.1").exists()


def test_write_replaces_another_models_parameters_and_keeps_the_rest(tmp_path):
    cfg = tmp_path / "c.toml"
    original = (ROOT / "configs" / "vhb4910.toml").read_text()
    cfg.write_text(original)
    res = runner.invoke(app, ["fit", "tensile", str(DATA / "synthetic_vhb4910_uniaxial.csv"), "--model", "gent",
                              "--write", str(cfg)])
    assert res.exit_code == 0, res.output
    data = tomllib.loads(cfg.read_text())
    assert data["material"]["model"] == "gent" and "alpha" not in data["material"]
    assert isinstance(data["material"]["mu"], str) and data["material"]["Jlim"] > 0
    assert data["cycle"] == tomllib.loads(original)["cycle"]
    assert "# where the fit holds; deg warns outside it" in cfg.read_text()
    assert (tmp_path / "c.toml.bak").read_text() == original


def test_write_never_touches_a_file_that_does_not_parse(tmp_path):
    cfg = tmp_path / "broken.toml"
    cfg.write_text("[material\nmodel = 'ogden'\n")
    res = runner.invoke(app, ["fit", "breakdown", str(DATA / "synthetic_vhb4910_breakdown.csv"), "--write", str(cfg)])
    assert res.exit_code == 1 and "invalid TOML" in res.stderr and "nothing written" in res.stderr
    assert cfg.read_text() == "[material\nmodel = 'ogden'\n"
    assert not list(tmp_path.glob("*.bak*"))


@pytest.mark.parametrize("content, expected", [
    ("stretch,strain\n1.1,2\n1.2,3\n1.3,4\n", "no column 'stress'"),
    ("stretch,stress\n1.1,2\n", "1 data points cannot determine 2 parameters"),
    ("stretch,stress\n1.1,2\n1.2,abc\n1.3,4\n1.4,5\n", "line 3, column 'stress': 'abc' is not a number"),
    ("# comment\nstretch,stress\n1.1,2\n0.9,3\n1.3,4\n1.4,5\n", "line 4: stretch 0.9 is below 1"),
    ("stretch,stress\n1.1,2\n1.2,nan\n1.3,4\n1.4,5\n", "line 3, column 'stress': 'nan' is not a finite number"),
    ("stretch,stress_furlong\n1.1,2\n1.2,3\n1.3,4\n", "'furlong' is not a unit of pressure"),
    ("stretch,stress\n", "a header but no data rows"),
    ("stretch,stress\n1.5,5\n1.9,5,7\n2.5,9\n3,12\n", "line 3 has 3 cells, the header 2"),
])
def test_bad_tensile_data(tmp_path, content, expected):
    p = tmp_path / "d.csv"
    p.write_text(content)
    res = runner.invoke(app, ["fit", "tensile", str(p)])
    assert res.exit_code == 1, res.output
    assert expected in res.stderr and "Traceback" not in res.output
    assert len(res.stderr.strip().splitlines()) == 1


def test_units_in_headers(tmp_path):
    lam = np.linspace(1.1, 4, 12)
    P = synthetic("neo_hookean", {"mu": 2e4}, lam, 0.0, 0)
    p = tmp_path / "mpa.csv"
    p.write_text("stretch,stress_MPa\n" + "\n".join(f"{float(a)!r},{float(b) / 1e6!r}" for a, b in zip(lam, P)))
    doc = json.loads(runner.invoke(app, ["fit", "tensile", str(p), "--model", "neo_hookean", "--json"]).stdout)
    assert doc["parameters"]["mu"] == pytest.approx(2e4, rel=1e-9)
    assert doc["shear_modulus_Pa"] == pytest.approx(2e4, rel=1e-9)


def test_fit_plots_hold_data_fit_and_residuals(tmp_path):
    res = runner.invoke(app, ["fit", "tensile", str(DATA / "synthetic_vhb4910_uniaxial.csv"), "--plot",
                              "--out", str(tmp_path)])
    assert res.exit_code == 0 and (tmp_path / "fit_tensile_ogden.png").exists()
    import matplotlib

    matplotlib.use("Agg")
    from degcli.present.fit_figures import tensile_figure

    lam = np.linspace(1.1, 5.0, 30)
    fig = tensile_figure(fit_tensile(lam, synthetic("ogden", SEED, lam, 0.02, 0)), "t")
    labels = [line.get_label() for ax in fig.axes for line in ax.get_lines()]
    assert "uniaxial data" in labels and any(lab.startswith("ogden fit (uniaxial)") for lab in labels)
    assert "uniaxial data - fit" in labels


def test_shipped_example_data_is_labelled_synthetic_or_measured_with_its_source():
    for p in DATA.glob("*.csv"):
        text = p.read_text()
        if p.name.startswith("synthetic_"):
            assert text.startswith("# SYNTHETIC data, not measured")
        else:  # measured: the paper and where the numbers were read
            assert "(measured data, not synthetic)" in text and "doi:" in text and "repository" in text, p.name


#: the least-squares optima of 3-term Ogden fits of Treloar's data (the objective of deg fit tensile: absolute
#: residuals over the data's small-strain modulus G0, sum of squares over sqrt(points)) within deg's bounds, found by an independent exhaustive search (scripts/bench_ogden_search.py:
#: 20 exponent magnitudes per sign, moduli by non-negative least squares for every triple, the best 25
#: refined in all six parameters with an analytic Jacobian)
TRELOAR_OPTIMA = {"uniaxial": 8.345130e-03, "planar": 5.168409e-04}


@pytest.mark.parametrize("case", sorted(TRELOAR_OPTIMA))
def test_three_term_ogden_fits_reach_the_optimum_on_measured_data(case):
    from degcli.fit.data import read_columns
    from degcli.fit.tensile import _NEO_SHAPE, LoadCase, _case_weights, fit_load_cases

    cols, _ = read_columns(DATA / f"treloar1944_{case}.csv", {"stretch": "dimensionless", "stress": "pressure"})
    data = LoadCase(case, cols["stretch"].values, cols["stress"].values, 1.0, case)
    fit = fit_load_cases([data], "ogden", 3)
    shape = _NEO_SHAPE[case](data.stretch)
    G0 = float(np.sum(shape * data.stress_Pa) / np.sum(shape**2))
    w = _case_weights(data, G0, False)
    objective = float(np.sum(((fit.predict(data.stretch, case) - data.stress_Pa) * w) ** 2))
    assert objective <= TRELOAR_OPTIMA[case] * (1 + 1e-3)
    assert objective >= TRELOAR_OPTIMA[case] * (1 - 1e-6)  # the reference is the optimum: not below it


# --- honest errors, dead terms, joint load cases (issue: fit that a materials scientist trusts) ----------

from degcli.fit.tensile import LoadCase, fit_load_cases  # noqa: E402

MC = [
    ("neo_hookean", {"mu": 2.2e4}, ["uniaxial"]),
    ("mooney_rivlin", {"C10": 1e4, "C01": 2e3}, ["uniaxial", "biaxial"]),
    ("yeoh", {"C1": 1e4, "C2": -50.0, "C3": 2.0}, ["uniaxial"]),
    ("arruda_boyce", {"mu": 1.2e4, "lambda_lock": 4.0}, ["uniaxial", "planar"]),
    ("ogden", SEED, ["uniaxial"]),
]  # gent: test_joint_errors_with_different_noise_and_point_counts, unequal noise across two cases


@pytest.mark.parametrize("model, truth, case_names", MC, ids=[m[0] for m in MC])
def test_standard_errors_match_a_monte_carlo_estimate(model, truth, case_names):
    m = Hyperelastic(model, {k: np.asarray(v, float) for k, v in truth.items()})
    grids = {"uniaxial": np.linspace(1.1, 5.0, 25), "biaxial": np.linspace(1.05, 3.0, 20),
             "planar": np.linspace(1.1, 4.0, 20)}
    rng = np.random.default_rng(42)
    exact = {c: m.stress(grids[c], c) for c in case_names}
    sigma = {c: 0.005 * exact[c].max() for c in case_names}
    est, ses = [], []
    for _ in range(200):
        cases = [LoadCase(c, grids[c], exact[c] + sigma[c] * rng.standard_normal(grids[c].size)) for c in case_names]
        f = fit_load_cases(cases, model, 1)
        est.append(np.concatenate([np.atleast_1d(f.parameters[k]) for k in truth]))
        ses.append(np.concatenate([np.atleast_1d(f.stderr[k]) for k in truth]))
    ratio = np.std(est, axis=0) / np.median(ses, axis=0)
    assert np.all(np.abs(ratio - 1) < 0.2), ratio
    # and the parameters are recovered
    mean = np.mean(est, axis=0)
    flat = np.concatenate([np.atleast_1d(np.asarray(v, float)) for v in truth.values()])
    assert np.allclose(mean, flat, rtol=0.02, atol=0)


TWO = {"mu": [25e3, 1.0], "alpha": [1.3, 8.0]}


def _cases(truth, names, noise=0.0, seed=0, model="ogden"):
    m = Hyperelastic(model, {k: np.asarray(v, float) for k, v in truth.items()})
    grids = {"uniaxial": np.linspace(1.1, 6.0, 25), "biaxial": np.linspace(1.05, 3.5, 20),
             "planar": np.linspace(1.1, 4.5, 20)}
    rng = np.random.default_rng(seed)
    return [LoadCase(c, grids[c], m.stress(grids[c], c) * (1 + noise * rng.standard_normal(grids[c].size)))
            for c in names]


def test_a_joint_fit_determines_the_second_term_that_uniaxial_data_cannot():
    joint = fit_load_cases(_cases(TWO, ["uniaxial", "biaxial", "planar"], 0.005, 1), "ogden", 2, relative=True)
    assert joint.parameters["mu"][1] == pytest.approx(1.0, rel=0.05)
    assert joint.parameters["alpha"][1] == pytest.approx(8.0, rel=0.01)
    assert [c.case for c in joint.per_case] == ["uniaxial", "biaxial", "planar"]
    assert all(c.r2 > 0.999 for c in joint.per_case)
    # uniaxial data alone take the mirror term (-1 Pa, -16): the same uniaxial curve, another material
    alone = fit_load_cases(_cases(TWO, ["uniaxial"], 0.005, 1), "ogden", 2, relative=True)
    assert alone.parameters["alpha"][1] < 0
    biaxial = _cases(TWO, ["biaxial"])[0]
    off = np.max(np.abs(alone.predict(biaxial.stretch, "biaxial") / biaxial.stress_Pa - 1))
    assert off > 0.05 > np.max(np.abs(joint.predict(biaxial.stretch, "biaxial") / biaxial.stress_Pa - 1))


def test_dead_and_duplicate_terms_are_reported_with_the_smaller_fit():
    fit = fit_load_cases(_cases(TWO, ["uniaxial"]), "ogden", 3)
    assert any("fewer terms in disguise" in w for w in fit.warnings)
    assert fit.fewer_terms is not None and fit.fewer_terms.terms == 2
    assert np.allclose(fit.fewer_terms.parameters["mu"], TWO["mu"], rtol=1e-6, atol=0)
    one = fit_load_cases(_cases(SEED, ["uniaxial"], 0.01, 3), "ogden", 2)
    assert one.fewer_terms is not None and one.fewer_terms.terms == 1
    assert any("is dead" in w or "share the exponent" in w for w in one.warnings)


def test_two_term_errors_are_not_understated():
    # the second term of uniaxial-only data is poorly determined: its relative error must say so
    fit = fit_load_cases(_cases(TWO, ["uniaxial"], 0.02, 5), "ogden", 2, relative=True)
    rel = abs(fit.stderr["mu"][1] / fit.parameters["mu"][1])
    assert rel > 0.02 or not np.isfinite(rel)
    assert fit.stderr["mu"][0] / fit.parameters["mu"][0] > 1e-4  # not "0.00 %"


def test_a_negative_exponent_is_found_for_one_term():
    lam = np.linspace(1.1, 5.0, 25)
    truth = {"mu": [-15721.0], "alpha": [-7.79]}
    fit = fit_tensile(lam, synthetic("ogden", truth, lam, 0.0, 0), "ogden", 1, "uniaxial")
    assert fit.parameters["alpha"][0] == pytest.approx(-7.79, rel=1e-6)


def test_three_term_fit_is_timed():
    """The fit reports its time (how fast it is, scripts/bench_fit.py measures: no wall-clock bound here)."""
    fit = fit_load_cases(_cases({"mu": [20e3, 3e3, -10.0], "alpha": [1.2, 4.0, -6.0]}, ["uniaxial", "biaxial"], 0.003),
                         "ogden", 3, relative=True)
    assert fit.seconds > 0.0
    assert fit.r2 > 0.999


def test_cli_joint_fit_records_what_it_was_fitted_on(tmp_path):
    files = []
    for c in _cases(TWO, ["uniaxial", "biaxial", "planar"], 0.005, 2):
        p = tmp_path / f"{c.case}.csv"
        p.write_text("stretch,stress_kPa\n" + "\n".join(f"{x:.6g},{y / 1e3:.8g}" for x, y in zip(c.stretch, c.stress_Pa)))
        files.append(p)
    cfg = tmp_path / "cfg.toml"
    res = runner.invoke(app, ["fit", "tensile", f"{files[0]}:uniaxial", f"{files[1]}:biaxial:2", f"{files[2]}:planar",
                              "--terms", "2", "--relative", "--json", "--write", str(cfg)])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert [c["case"] for c in doc["cases"]] == ["uniaxial", "biaxial", "planar"]
    assert doc["cases"][1]["weight"] == 2.0 and doc["seconds"] > 0
    written = tomllib.loads(cfg.read_text())["material"]
    assert written["fitted_load_cases"] == ["biaxial", "planar", "uniaxial"]
    assert written["fitted_stretch_range"] == [1.05, 6.0]
    res = runner.invoke(app, ["cycle", "run", str(cfg), "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    # uniaxial only: the equal-biaxial cycle is warned about
    res = runner.invoke(app, ["fit", "tensile", str(files[0]), "--terms", "2", "--write", str(tmp_path / "u.toml")])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["cycle", "run", str(tmp_path / "u.toml"), "--json", "--no-plot"])
    assert any("fitted on uniaxial data only" in w for w in json.loads(res.stdout)["warnings"])


def test_cli_bad_load_case_spec(tmp_path):
    p = tmp_path / "d.csv"
    p.write_text("stretch,stress\n1.1,1\n1.5,2\n2,3\n")
    res = runner.invoke(app, ["fit", "tensile", f"{p}:shear"])
    assert res.exit_code == 1 and "'shear' is not a load case" in res.stderr
    res = runner.invoke(app, ["fit", "tensile", f"{p}:biaxial:heavy"])
    assert res.exit_code == 1 and "the weight 'heavy' is not a number" in res.stderr


def test_an_unstable_model_within_the_cycle_is_refused(tmp_path):
    from conftest import write_seed_config

    # an Ogden exponent below 1: the equal-biaxial stress lam^(alpha-1) - lam^(-2 alpha-1) falls beyond 2.5
    cfg = write_seed_config(tmp_path, "unstable", [('mu = ["29.54 kPa"]', 'mu = ["60 kPa"]'),
                                                   ("alpha = [1.615]", "alpha = [0.3]")])
    res = runner.invoke(app, ["cycle", "run", str(cfg), "--no-plot"])
    assert res.exit_code == 1
    assert "unstable (Drucker)" in res.stderr and "stress falls between stretch" in res.stderr


def test_joint_errors_with_different_noise_and_point_counts():
    # uniaxial: 60 points at 1 kPa noise; biaxial: 12 points at 8 kPa: the sandwich covariance, not a pooled one
    g = Hyperelastic("gent", {"mu": 2.5e4, "Jlim": 60.0})
    rng = np.random.default_rng(3)
    lu, lb = np.linspace(1.1, 5.0, 60), np.linspace(1.05, 3.0, 12)
    est, ses = [], []
    for _ in range(200):
        cases = [LoadCase("uniaxial", lu, g.stress(lu, "uniaxial") + 1e3 * rng.standard_normal(60)),
                 LoadCase("biaxial", lb, g.stress(lb, "biaxial") + 8e3 * rng.standard_normal(12))]
        f = fit_load_cases(cases, "gent", 1)
        est.append([f.parameters["mu"], f.parameters["Jlim"]])
        ses.append([f.stderr["mu"], f.stderr["Jlim"]])
    ratio = np.std(est, axis=0) / np.median(ses, axis=0)
    assert np.all(np.abs(ratio - 1) < 0.2), ratio


def test_noiseless_data_have_vanishing_errors():
    lam = np.linspace(1.1, 5.0, 25)
    fit = fit_tensile(lam, synthetic("ogden", {"mu": [2e4], "alpha": [2.0]}, lam, 0.0, 0), "ogden", 1)
    assert fit.stderr["mu"][0] < 1e-6 * 2e4 and not fit.warnings


def test_a_live_term_with_a_tiny_modulus_is_not_called_dead():
    truth = {"mu": [30e3, 50.0], "alpha": [1.5, 5.0]}
    lam = np.linspace(1.1, 3.0, 25)
    fit = fit_tensile(lam, synthetic("ogden", truth, lam, 0.003, 0), "ogden", 2)
    assert fit.fewer_terms is None and not any("dead" in w for w in fit.warnings)


def test_more_terms_never_fit_worse():
    cases = _cases(TWO, ["biaxial"], 0.01, 4)
    rmse = [fit_load_cases(cases, "ogden", k).rmse_Pa for k in (1, 2, 3)]
    assert rmse[1] <= rmse[0] * (1 + 1e-9) and rmse[2] <= rmse[1] * (1 + 1e-9)


def test_many_terms_do_not_crash_and_too_many_are_refused(tmp_path):
    data = DATA / "synthetic_vhb4910_uniaxial.csv"
    res = runner.invoke(app, ["fit", "tensile", str(data), "--terms", "7"])
    assert res.exit_code == 1 and "--terms: need 1 to 6 terms" in res.stderr


def test_a_written_two_term_fit_reads_back(tmp_path):
    data = DATA / "synthetic_vhb4910_uniaxial.csv"
    res = runner.invoke(app, ["fit", "tensile", str(data), "--terms", "2", "--write", str(tmp_path / "t.toml")])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["cycle", "run", str(tmp_path / "t.toml"), "--no-plot"])
    assert res.exit_code == 0, res.output


def test_units_of_the_columns_option_hold_for_bare_headers(tmp_path):
    lam = np.linspace(1.1, 4.0, 20)
    P = synthetic("ogden", SEED, lam, 0.0, 0)
    L0, w, t = 0.02, 0.01, 0.001
    p = tmp_path / "fd.csv"
    p.write_text("displacement,force\n" + "\n".join(f"{(x - 1) * L0 * 1e3:.9g},{y * w * t:.9g}" for x, y in zip(lam, P)))
    res = runner.invoke(app, ["fit", "tensile", str(p), "--columns", "displacement_mm,force_N", "--gauge-length", "20 mm",
                              "--width", "10 mm", "--thickness", "1 mm", "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["parameters"]["mu"][0] == pytest.approx(29.54e3, rel=1e-5)


def test_a_fit_outside_the_valid_range_is_an_error_not_a_block_deg_rejects(tmp_path):
    """Data near the smallest stress deg reads fit a modulus below the smallest it accepts: exit 1, nothing
    printed as TOML, nothing written."""
    lam = np.linspace(1.5, 3.0, 12)
    data = tmp_path / "tiny.csv"
    np.savetxt(data, np.c_[lam, 0.95e-6 * (lam - lam**-2)], delimiter=",", header="stretch,stress", comments="")
    film = tmp_path / "film.toml"
    res = runner.invoke(app, ["fit", "tensile", str(data), "--model", "neo_hookean", "--write", str(film)])
    assert res.exit_code == 1
    assert "material.mu: 9.5e-07 Pa is outside the valid range" in res.output
    assert "TOML" not in res.stdout and not film.exists()


@pytest.mark.parametrize("table, updates, remove, expected", [
    ("material", {"model": "neo_hookean", "mu": "2.38e-10 kPa"}, ("alpha",), "material.mu: 2.38e-07 Pa"),
    ("material", {"permittivity": "1e-20 F/m"}, ("relative_permittivity",), "material.permittivity"),
    ("material.breakdown", {"coefficients": [0.0009], "unit": "MV/m", "stretch_range": [1.0, 3.0]}, (),
     "breakdown field is 900 V/m"),
    ("material.breakdown", {"coefficients": [-1.0, 2.0], "unit": "MV/m", "stretch_range": [1.0, 3.0]}, (),
     "not positive at stretch 2"),
    ("material.viscoelastic", {"shear_moduli": ["1e-12 kPa"], "relaxation_times": ["1 s"]}, (), "shear_moduli.0"),
])
def test_every_fitted_block_is_checked_by_the_config_schema(table, updates, remove, expected):
    from degcli.fit.toml_block import block_problem

    problem = block_problem(table, updates, remove)
    assert problem is not None and expected in problem
    assert block_problem("material", {"model": "neo_hookean", "mu": "20 kPa"}, ("alpha",)) is None


@pytest.mark.parametrize("hi, warned", [(5.0, True), (6.0, False)])
def test_the_extrapolation_warning_compares_what_the_model_sees(tmp_path, hi, warned):
    """Uniaxial data to 5 reach I1 = 25.4, short of the equal-biaxial cycle's 32 at 4; data to 6 (I1 = 36.3)
    cover it, although 6 and 4 are different stretches of different load cases either way."""
    from degcli.design import Design

    text = (Path(__file__).resolve().parents[1] / "configs" / "vhb4910.toml").read_text().replace(
        "alpha = [1.615]", f'alpha = [1.615]\nfitted_load_cases = ["uniaxial"]\nfitted_stretch_range = [1.1, {hi}]')
    p = tmp_path / "f.toml"
    p.write_text(text)
    ext = [w for w in Design.load(p).warnings() if "extrapolated" in w]
    if warned:
        assert ext == ["material: the ogden model was fitted on uniaxial stretches 1.1 to 5 (the invariant I1 up "
                       "to 25.4); the cycle (equal-biaxial 1 to 4) takes it to I1 = 32, where the fit is extrapolated"]
    else:
        assert ext == []


def test_a_breakdown_fit_suggests_the_degree_its_data_support():
    """The shipped example's cubic has coefficients uncertain to 82-119 %: the AICc of every degree says a
    quadratic is better supported, and the fit says so (and the JSON gives the comparison)."""
    res = runner.invoke(app, ["fit", "breakdown", str(DATA / "synthetic_vhb4910_breakdown.csv"), "--degree", "3",
                              "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["best_degree"] == 2 and set(doc["aicc"]) >= {"0", "1", "2", "3"}
    assert min(doc["aicc"], key=doc["aicc"].get) == "2"
    # the document is the library's (it names its parameter), the command line's warning its option
    assert any("use degree 2" in w and "uncertain to 119%" in w for w in doc["warnings"])
    said = runner.invoke(app, ["fit", "breakdown", str(DATA / "synthetic_vhb4910_breakdown.csv"), "--degree", "3"])
    assert "deg: warning: " in said.stderr and "use --degree 2" in said.stderr
    quiet = json.loads(runner.invoke(app, ["fit", "breakdown", str(DATA / "synthetic_vhb4910_breakdown.csv"),
                                           "--degree", "2", "--json"]).stdout)
    assert not any("--degree" in w for w in quiet["warnings"])


def test_a_breakdown_field_that_is_not_positive_is_refused(tmp_path):
    p = tmp_path / "b.csv"
    p.write_text("stretch,field_MV_per_m\n1,20\n2,30\n3,-5\n4,40\n5,45\n")
    res = runner.invoke(app, ["fit", "breakdown", str(p)])
    assert res.exit_code == 1 and res.stderr.strip() == f"deg: error: {p}: line 4: breakdown field -5e+06 V/m is not positive"
