"""One verdict: `deg sweep`'s "within limits" and its best design agree with `deg limits`, design by design."""

import json

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from degcli.cli.main import app
from degcli.core.batch import summarise_cycles
from degcli.core.cycles import run_seed_cycle
from degcli.core.verdict import verdict
from degcli.design import Design

from conftest import write_seed_config

runner = CliRunner()
SEED = Design.load()


def test_min_stress_and_force_control_fail_the_sweep_as_they_fail_limits(tmp_path):
    # the reproductions of the issue: deg limits exits 3, and the sweep used to call them within limits
    for name, edits in (("slack", [('min_stress = "0 Pa"', 'min_stress = "1 kPa"')]),
                        ("force", [('phi_in = "1 kV"', 'phi_in = "3 kV"'),
                                   ('min_stress = "0 Pa"', 'min_stress = "0 Pa"\nmechanical_control = "force"')])):
        cfg = write_seed_config(tmp_path, name, edits)
        assert runner.invoke(app, ["limits", str(cfg), "--json"]).exit_code == 3
        res = runner.invoke(app, ["sweep", "lambda_m", "--from", "4", "--to", "4.5", "--steps", "2", "-c", str(cfg),
                                  "--json", "--no-plot"])
        doc = json.loads(res.stdout)
        assert doc["points"][0]["within_limits"] is False and doc["best"] is None


@settings(max_examples=30, deadline=None)
@given(lam=st.floats(1.3, 5.0), phi=st.floats(100.0, 12000.0), min_stress=st.sampled_from([0.0, 500.0, 3000.0]),
       force=st.booleans(), safety=st.floats(1.0, 2.5), rupture=st.one_of(st.none(), st.floats(2.0, 6.0)))
def test_sweep_and_limits_agree_design_by_design(lam, phi, min_stress, force, safety, rupture):
    changes = {"lambda_m": lam, "phi_in": phi, "min_stress": min_stress, "breakdown_safety": safety}
    design = SEED.replace(**changes)
    if force:
        design = Design.from_dict({**design._data, "cycle": {**design._data["cycle"], "mechanical_control": "force"}})
    if rupture is not None:
        design = design.replace(rupture_stretch=rupture) if rupture > 1 else design
    from degcli.api import check_limits

    report = check_limits(design)
    membrane, spec = design.batch(3)  # a batch of three copies, several chunks
    batch = summarise_cycles(membrane, spec, design.shape, chunk=2)
    assert list(batch["within_limits"]) == [report.within_limits] * 3
    assert report.to_dict()["within_limits"] == report.within_limits


def test_the_verdict_of_a_batch_is_the_verdict_of_each_design():
    n = 40
    rng = np.random.default_rng(0)
    over = {"cycle.lambda_m": rng.uniform(1.3, 5.0, n), "cycle.phi_in": rng.uniform(100, 12000, n),
            "cycle.min_stress": rng.choice([0.0, 2000.0], n)}
    membrane, spec = SEED.batch(n, over)
    batch = verdict(run_seed_cycle(membrane, spec))
    assert batch.within_limits.any() and not batch.within_limits.all()
    for i in range(n):
        one = verdict(run_seed_cycle(*SEED.batch(1, {k: v[i:i + 1] for k, v in over.items()})))
        assert one.within_limits[0] == batch.within_limits[i]
        assert one.violations() == batch.violations(i)
