"""deg uq: the spread of the harvest against closed forms, the probability of staying within limits against
the normal distribution, Sobol indices against their first-order values, reproducibility and bad input."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import degcli as deg
from degcli.cli.main import app
from degcli.config import ConfigError
from degcli.design import Design

from conftest import SEED_CONFIG

runner = CliRunner()
CONFIGS_UNCERTAIN = SEED_CONFIG.parent / "vhb4910_uncertain.toml"


def uncertain(tmp_path, entries: str, edits=(), name="u"):
    text = SEED_CONFIG.read_text()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    p = tmp_path / f"{name}.toml"
    p.write_text(text + "\n" + entries)
    return p


ONE_PERCENT = """
[[uncertainty]]
parameter = "material.permittivity"
distribution = "normal"
sd = "1 %"

[[uncertainty]]
parameter = "phi_in"
distribution = "normal"
sd = "1 %"

[[uncertainty]]
parameter = "L3"
distribution = "normal"
sd = "1 %"
"""


def test_constant_voltage_harvest_spread_and_sobol_indices_follow_the_closed_form(tmp_path):
    """harvest = phi^2 (C(lambda_m) - C(lambda_min)) / 2 with C proportional to eps / L3: with 1 % normal errors
    on eps, phi_in and L3 its relative sd is sqrt(1 + 4 + 1) % and the first-order Sobol indices are 1/6,
    4/6, 1/6 (to first order in the errors)."""
    p = uncertain(tmp_path, ONE_PERCENT, [("[cycle]", '[cycle]\nshape = "constant_voltage"')])
    design = Design.load(p)
    r = deg.uq(design, samples=20000, sensitivity=True, sensitivity_samples=4096)
    h = r.outputs["harvested_J"]
    nominal = r.nominal["energy_J.harvested"]
    assert h.mean == pytest.approx(nominal, rel=1e-3)
    assert h.sd / nominal == pytest.approx(np.sqrt(6.0) / 100.0, rel=0.02)
    s = r.sensitivity["harvested_J"]
    for path, share in (("material.permittivity", 1 / 6), ("cycle.phi_in", 4 / 6), ("geometry.L3", 1 / 6)):
        assert s.first_order[path] == pytest.approx(share, abs=0.03), path
        assert s.total[path] == pytest.approx(share, abs=0.03), path
        lo, hi = s.first_order_interval[path]
        assert lo <= s.first_order[path] <= hi
    assert r.invalid_samples == 0 and r.size == 20000


def test_the_probability_within_limits_of_a_normal_priming_voltage_is_the_normal_cdf(tmp_path):
    """phi_in normal with its mean one sd below the largest phi_in of the operating window (where the seed
    cycle meets its first limit at c): P(within limits) = Phi(1) = 0.8413."""
    window = deg.check_limits(Design.load(SEED_CONFIG)).window
    top = window.phi_in_max_V
    sd = 0.02 * top
    p = uncertain(tmp_path, f'[[uncertainty]]\nparameter = "phi_in"\ndistribution = "normal"\nsd = "{sd} V"\n',
                  [('phi_in = "1 kV"', f'phi_in = "{top - sd} V"')])
    r = deg.uq(Design.load(p), samples=20000)
    assert r.probability_within_limits == pytest.approx(0.841345, abs=0.004)
    assert set(r.violations) == {window.binding}
    assert r.probability_stderr == pytest.approx(np.sqrt(0.8413 * 0.1587 / 20000), rel=0.05)


def test_the_same_seed_gives_the_same_numbers_bit_for_bit(tmp_path):
    p = uncertain(tmp_path, ONE_PERCENT)
    a = runner.invoke(app, ["uq", str(p), "--samples", "300", "--json", "--no-plot", "--seed", "7"])
    b = runner.invoke(app, ["uq", str(p), "--samples", "300", "--json", "--no-plot", "--seed", "7"])
    assert a.exit_code == b.exit_code == 0, a.output
    da, db = json.loads(a.stdout), json.loads(b.stdout)
    da.pop("seconds"), db.pop("seconds")
    assert da == db
    c = json.loads(runner.invoke(app, ["uq", str(p), "--samples", "300", "--json", "--no-plot"]).stdout)
    assert c["harvested_J"]["mean"] != da["harvested_J"]["mean"]


def test_the_document_table_and_figures(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    p = uncertain(tmp_path, ONE_PERCENT + """
[[uncertainty]]
parameter = "material.breakdown.factor"
distribution = "weibull"
shape = 12
scale = 1.0
""", [('phi_in = "1 kV"', 'phi_in = "4.5 kV"')])
    res = runner.invoke(app, ["uq", str(p), "--samples", "512", "--sensitivity", "--sensitivity-samples", "256",
                              "--out", str(tmp_path / "figs"), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert {"samples", "harvested_J", "probability_within_limits", "violations", "invalid_samples", "sensitivity",
            "seconds", "inputs", "figures"} <= set(doc)
    assert set(doc["harvested_J"]) >= {"mean", "sd", "p05", "p50", "p95", "mean_stderr"}
    assert 0 < doc["probability_within_limits"] < 1 and doc["violations"]
    assert set(doc["sensitivity"]) == {"harvested_J", "within_limits"}
    assert set(doc["sensitivity"]["harvested_J"]) == {"material.permittivity", "cycle.phi_in", "geometry.L3",
                                                      "material.breakdown.factor"}
    assert sorted(f.rsplit("/", 1)[1] for f in doc["figures"]) == ["uq_harvest.png", "uq_sensitivity.png"]
    from degcli.present.uq_figures import harvest_histogram, sensitivity_bars

    r = deg.uq(Design.load(p), samples=512, sensitivity=True, sensitivity_samples=256)
    fig = harvest_histogram(r, "t")
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[0].startswith("within limits (") and labels[2].startswith("the design itself")
    assert ax.get_xlabel() == "harvested energy per cycle [J]"
    bars = sensitivity_bars(r, "t")
    assert [a.get_xlabel() for a in bars.axes] == ["Sobol index of the harvest", "Sobol index of staying within limits"]
    table = runner.invoke(app, ["uq", str(p), "--samples", "256", "--no-plot"], terminal_width=100).stdout
    assert "probability of staying within all limits" in table and "Spread over the valid samples" in table
    frame = r.to_pandas()
    assert len(frame) == 512 and "cycle.phi_in" in frame and "energy_J.harvested" in frame


def test_samples_outside_the_valid_range_are_counted_not_run(tmp_path):
    p = uncertain(tmp_path, '[[uncertainty]]\nparameter = "L3"\ndistribution = "normal"\nsd = "60 %"\n')
    r = deg.uq(Design.load(p), samples=1000, method="random")
    assert 0 < r.invalid_samples < 1000 and len(r.columns["energy_J.harvested"]) == 1000 - r.invalid_samples
    assert np.all(r.samples["geometry.L3"][r.valid] > 0)


@pytest.mark.parametrize("entry, message", [
    ('parameter = "permitivity"\ndistribution = "normal"\nsd = "1 %"',
     "uncertainty.0.parameter: unknown parameter 'permitivity' (did you mean permittivity?)"),
    ('parameter = "L3"\ndistribution = "normal"', "uncertainty.0.sd: missing"),
    ('parameter = "L3"\ndistribution = "normal"\nsd = "-1 %"', "uncertainty.0.sd: must be positive"),
    ('parameter = "L3"\ndistribution = "normall"\nsd = "1 %"', "did you mean 'normal'?"),
    ('parameter = "L3"\ndistribution = "uniform"\nlow = "2 mm"\nhigh = "1 mm"', "uncertainty.0.high: must exceed low"),
    ('parameter = "L3"\ndistribution = "uniform"\nlow = "-1 mm"\nhigh = "1 mm"',
     "uncertainty.0.low: geometry.L3 = -0.001 is not a valid design: geometry.L3: must be positive"),
    ('parameter = "lambda_m"\ndistribution = "triangular"\nlow = "3.5"\nhigh = "40"',
     "uncertainty.0.high: cycle.lambda_m = 40 is not a valid design"),
    ('parameter = "L3"\ndistribution = "weibull"\nshape = -2\nscale = 1', "uncertainty.0.shape: must be a positive"),
    ('parameter = "L3"\ndistribution = "normal"\nsd = "1 kV"', "uncertainty.0.sd: '1 kV' is not a length"),
    ('parameter = "L3"\ndistribution = "triangular"\nlow = "2 mm"\nhigh = "3 mm"', "mode at the design value"),
    ('parameter = "L3"\ndistribution = "normal"\nsd = "a few %"', "uncertainty.0.sd: 'a few %' is not a number of percent"),
    ('parameter = "min_stress"\ndistribution = "lognormal"\nsd = "1 kPa"',
     "uncertainty.0.distribution: a lognormal input needs a positive design value"),
    ('parameter = "material.fits"\ndistribution = "fit"', "a 'fit' distribution is of material.fit"),
    ('parameter = "L3"\ndistribution = "normal"\nsd = "1 %"\n\n[[uncertainty]]\nparameter = "geometry.L3"\n'
     'distribution = "uniform"\nlow = "0.9 mm"\nhigh = "1.1 mm"', "uncertainty.1.parameter: geometry.L3 is uncertain twice"),
])
def test_bad_uncertainty_entries_are_one_line_naming_the_entry(tmp_path, entry, message):
    p = uncertain(tmp_path, f"[[uncertainty]]\n{entry}\n")
    res = runner.invoke(app, ["uq", str(p), "--no-plot"])
    assert res.exit_code == 1
    line = res.stderr.strip()
    assert "\n" not in line and message in line, line


def test_a_config_without_uncertainty_is_told_what_to_add():
    res = runner.invoke(app, ["uq", "--no-plot"])
    assert res.exit_code == 1 and "no [[uncertainty]] entries" in res.stderr


def test_the_breakdown_factor_scales_the_breakdown_field():
    d = Design.load(SEED_CONFIG)
    m1, _ = d.batch(1)
    m2, _ = d.replace(**{"material.breakdown.factor": 0.8}).batch(1)
    lam = np.linspace(1, 5, 9)
    assert np.allclose(m2.breakdown_field(lam), 0.8 * m1.breakdown_field(lam), rtol=1e-15, atol=0)


def test_the_best_design_at_a_stated_reliability_has_the_normal_quantile_margin(tmp_path):
    """phi_in normal with a 2 % relative sd (moving with the design): the best phi_in that stays within limits
    with probability 0.99 is the window's largest phi_in divided by (1 + 2.326 x 0.02)."""
    window = deg.check_limits(Design.load(SEED_CONFIG)).window
    p = uncertain(tmp_path, '[[uncertainty]]\nparameter = "phi_in"\ndistribution = "normal"\nsd = "2 %"\n')
    opt = deg.optimize(Design.load(p), "phi_in", reliability=0.99, reliability_samples=400)
    expected = window.phi_in_max_V / (1.0 + 2.326348 * 0.02)
    assert opt.best["cycle.phi_in"] == pytest.approx(expected, rel=3e-3)
    assert opt.probability_within_limits >= 0.99 and opt.binding[0] == "reliability"
    doc = opt.to_dict()
    assert doc["reliability"] == {"required": 0.99, "probability_within_limits": opt.probability_within_limits,
                                  "samples": 400}


def test_reliability_needs_uncertainty_and_a_probability(tmp_path):
    res = runner.invoke(app, ["optimize", "--vary", "phi_in", "--reliability", "0.99"])
    assert res.exit_code == 1 and "no [[uncertainty]] entries" in res.stderr
    p = uncertain(tmp_path, '[[uncertainty]]\nparameter = "phi_in"\ndistribution = "normal"\nsd = "2 %"\n')
    res = runner.invoke(app, ["optimize", str(p), "--vary", "phi_in", "--reliability", "1.5"])
    assert res.exit_code == 1 and "a probability between 0 and 1" in res.stderr


def test_a_fit_records_its_covariance_and_samples_reproduce_it(tmp_path):
    """deg fit --write records each fit's covariance ([material.fit.NAME]); distribution = "fit" draws a
    correlated normal about the design values whose sample covariance is the recorded one, within its
    sampling error."""
    from pathlib import Path

    data = Path(__file__).resolve().parents[1] / "configs" / "data"
    film = tmp_path / "film.toml"
    for args in (["tensile", str(data / "synthetic_vhb4910_uniaxial.csv"), "--model", "ogden"],
                 ["breakdown", str(data / "synthetic_vhb4910_breakdown.csv")],
                 ["permittivity", str(data / "synthetic_vhb4910_capacitance.csv"), "--area", "1600 mm^2",
                  "--thickness", "1 mm"]):
        res = runner.invoke(app, ["fit", *args, "--write", str(film)])
        assert res.exit_code == 0, res.output
    film.write_text(film.read_text() + '\n[[uncertainty]]\nparameter = "material.fit"\ndistribution = "fit"\n')
    design = Design.load(film)
    recorded = design.config.material.fit
    assert set(recorded) == {"tensile", "breakdown", "permittivity"}
    assert recorded["tensile"].parameters == ["material.mu.0", "material.alpha.0"]
    from degcli.uncertainty import draw, factors, uncertain_inputs

    inputs = uncertain_inputs(design)
    assert factors(inputs) == ["material.fit.tensile", "material.fit.breakdown", "material.fit.permittivity"]
    n = 20000
    x = draw(inputs, n, "random", 3)
    for name, rec in recorded.items():
        cov = np.asarray(rec.covariance)
        sample = np.cov(np.stack([x[p] for p in rec.parameters]))
        sd = np.sqrt(np.outer(np.diag(cov), np.diag(cov)))
        # the sample covariance's standard error: sqrt((C_ij^2 + C_ii C_jj) / n)
        err = np.sqrt((cov**2 + sd**2) / n)
        assert np.all(np.abs(np.atleast_2d(sample) - cov) < 5 * err), name
        means = np.array([x[p].mean() for p in rec.parameters])
        nominal = np.array([design.parameters()[p].value for p in rec.parameters])
        assert np.all(np.abs(means - nominal) < 5 * np.sqrt(np.diag(cov) / n)), name
    r = deg.uq(design, samples=500, sensitivity=True, sensitivity_samples=256)
    assert r.invalid_samples == 0
    assert set(r.sensitivity["harvested_J"].first_order) == set(factors(inputs))


def test_a_fit_entry_without_a_recorded_covariance_is_one_line(tmp_path):
    p = uncertain(tmp_path, '[[uncertainty]]\nparameter = "material.fit"\ndistribution = "fit"\n')
    res = runner.invoke(app, ["uq", str(p), "--no-plot"])
    assert res.exit_code == 1
    line = res.stderr.strip()
    assert "\n" not in line and "uncertainty.0.parameter: material.fit records no covariance" in line
    assert "written into the config (deg fit)" in line


def test_reliability_moves_every_distribution_with_the_design():
    """A film twice as thick at twice the voltage holds the same charge per area and field: with its
    thickness band (uniform +-7 %) moved with it, its probability of staying within limits is the same."""
    from degcli.uncertainty import Reliability

    rel = Reliability(Design.load(CONFIGS_UNCERTAIN), 200)
    p = rel.probability({"geometry.L3": np.array([1e-3, 2e-3]), "cycle.phi_in": np.array([4000.0, 8000.0])})
    assert 0.5 < p[0] < 1.0 and p[1] == pytest.approx(p[0], abs=1e-12)


def test_an_input_whose_design_value_is_zero_is_sampled(tmp_path):
    p = uncertain(tmp_path, '[[uncertainty]]\nparameter = "min_stress"\ndistribution = "uniform"\n'
                            'low = "0 kPa"\nhigh = "1 kPa"\n')
    r = deg.uq(Design.load(p), samples=200)
    assert r.invalid_samples == 0 and r.size == 200
    # the relaxed film at a (stretch 1) carries no stress: any s_min above 0 is lost there, in every sample
    assert r.probability_within_limits == 0.0 and r.violations == {"tension": 200}


def test_lognormal_and_triangular_inputs_have_their_stated_moments(tmp_path):
    """A lognormal input has the design value as its mean and the stated sd; a triangular one has the mean
    (low + high + mode) / 3 and the sd of its closed form; every method draws them (random, lhs, sobol)."""
    from degcli.uncertainty import draw, uncertain_inputs

    p = uncertain(tmp_path, '[[uncertainty]]\nparameter = "L3"\ndistribution = "lognormal"\nsd = "10 %"\n\n'
                            '[[uncertainty]]\nparameter = "phi_in"\ndistribution = "triangular"\n'
                            'low = "0.8 kV"\nhigh = "1.5 kV"\n')
    design = Design.load(p)
    inputs = uncertain_inputs(design)
    L3, phi = design.parameters()["geometry.L3"].value, design.parameters()["cycle.phi_in"].value
    lo, hi = 800.0, 1500.0
    tri_mean = (lo + hi + phi) / 3.0
    tri_sd = np.sqrt((lo * lo + hi * hi + phi * phi - lo * hi - lo * phi - hi * phi) / 18.0)
    for method in ("lhs", "sobol", "random"):
        x = draw(inputs, 4096, method, seed=3)
        assert np.all(x["geometry.L3"] > 0)
        assert np.mean(x["geometry.L3"]) == pytest.approx(L3, rel=1e-2)
        assert np.std(x["geometry.L3"]) == pytest.approx(0.1 * L3, rel=5e-2)
        assert lo <= x["cycle.phi_in"].min() and x["cycle.phi_in"].max() <= hi
        assert np.mean(x["cycle.phi_in"]) == pytest.approx(tri_mean, rel=2e-3)
        assert np.std(x["cycle.phi_in"]) == pytest.approx(tri_sd, rel=5e-2)
    # about another design value (a reliability search), each moves with it: the lognormal's mean and sd
    # in proportion, the triangle's band and mode scaled by the same factor
    u = np.array([0.1, 0.5, 0.9])
    for x in inputs:
        assert np.allclose(x.ppf_at(2.0 * x.nominal, u), 2.0 * x.ppf_at(x.nominal, u), rtol=1e-12, atol=0)
    with pytest.raises(deg.ParameterError, match="method: 'halton' is not one of"):
        draw(inputs, 8, "halton")


@pytest.mark.parametrize("call, message", [
    (lambda d: deg.uq(d, samples=0), "samples: need 2 to 10000000, got 0"),
    (lambda d: deg.uq(d, samples=1), "samples: need 2 to 10000000, got 1"),  # (one sample has no spread)
    (lambda d: deg.uq(d, samples=8, seed=-1), "seed: must be a whole number from 0 to 4294967295, got -1"),
    (lambda d: deg.uq(d, samples=8, sensitivity=True, sensitivity_samples=0),
     "sensitivity_samples: the base sample must be a power of 2, got 0"),
    (lambda d: deg.sweep(d, "lambda_m=2..5:3", sample=4, seed=-1), "seed: must be a whole number from 0 to"),
    (lambda d: deg.uq(d, samples=100, sensitivity=True, sensitivity_samples=300),
     "sensitivity_samples: the base sample must be a power of 2, got 300"),
    (lambda d: deg.optimize(d, "phi_in", reliability=0.9, reliability_samples=5),
     "reliability_samples: need 10 to 1000000, got 5"),
])
def test_bad_sample_counts_name_their_argument(call, message):
    with pytest.raises(deg.ParameterError, match=message):
        call(Design.load(CONFIGS_UNCERTAIN))


def test_statistics_of_no_sample_are_nan_not_an_error():
    from degcli.uncertainty import statistics

    st = statistics(np.array([]))
    assert np.isnan(st.mean) and np.isnan(st.sd) and all(np.isnan(v) for v in st.percentiles.values())
    one = statistics(np.array([2.0]))
    assert one.mean == 2.0 and one.sd == 0.0
