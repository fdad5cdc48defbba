"""Configuration: the bundled seed, units, and one clear line for every kind of bad input."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from conftest import write_seed_config
from degcli.config import ConfigError, parse_config
from degcli.design import Design

ROOT = Path(__file__).resolve().parents[1]
SEED_TEXT = (ROOT / "configs" / "vhb4910.toml").read_text()


def test_bundled_config_is_the_example_config():
    bundled = (ROOT / "degcli" / "data" / "vhb4910.toml").read_text()
    assert bundled == SEED_TEXT


def test_seed_values_in_si():
    design = Design.load()
    cfg, name = design.config, design.name
    assert name == "vhb4910"
    assert cfg.material.parameters["mu"] == [29540.0]
    assert cfg.material.permittivity_F_per_m == pytest.approx(4.832e-11)
    assert (cfg.geometry.L1, cfg.geometry.L3) == (pytest.approx(0.04), pytest.approx(1e-3))
    assert cfg.cycle.phi_in == pytest.approx(1000.0)
    m, spec = design.batch()
    assert m.breakdown.field(1.0)[0] == pytest.approx(28.46143e6)


def test_plain_numbers_are_si_and_relative_permittivity():
    text = SEED_TEXT.replace('L1 = "40 mm"', "L1 = 0.04").replace(
        'permittivity = "4.832e-11 F/m"', "relative_permittivity = 5.457")
    cfg = parse_config(tomllib.loads(text))
    assert cfg.geometry.L1 == 0.04
    assert cfg.material.permittivity_F_per_m == pytest.approx(5.457 * 8.8541878128e-12)


@pytest.mark.parametrize("model, block", [
    ("mooney_rivlin", 'C10 = "10 kPa"\nC01 = "2 kPa"'),
    ("yeoh", 'C1 = "10 kPa"\nC2 = "-0.1 kPa"\nC3 = "0.005 kPa"'),
    ("arruda_boyce", 'mu = "12 kPa"\nlambda_lock = 5.0'),
])
def test_invariant_models_load_and_run(model, block):
    from degcli.core.cycles import run_seed_cycle

    text = SEED_TEXT.replace('model = "ogden"', f'model = "{model}"').replace(
        'mu = ["29.54 kPa"]              # lists of equal length, one entry per term\nalpha = [1.615]', block)
    r = run_seed_cycle(*Design.from_dict(tomllib.loads(text)).batch())
    assert abs(r.balance_residual[0]) < 1e-12 and r.harvested_J[0] > 0
    with pytest.raises(ConfigError, match="not a parameter of the"):
        parse_config(tomllib.loads(text.replace("[material.breakdown]", 'alpha = [2.0]\n[material.breakdown]')))


def test_arruda_boyce_runs_in_every_command(tmp_path):
    from typer.testing import CliRunner

    from degcli.cli.main import app

    text = SEED_TEXT.replace('model = "ogden"', 'model = "arruda_boyce"').replace(
        'mu = ["29.54 kPa"]              # lists of equal length, one entry per term\nalpha = [1.615]',
        'mu = "12 kPa"\nlambda_lock = 5.0')
    cfg = tmp_path / "ab.toml"
    cfg.write_text(text)
    runner = CliRunner()
    for args in (["cycle", "run", str(cfg), "--no-plot", "--json"], ["limits", str(cfg), "--json"],
                 ["sweep", "lambda_lock", "--from", "3", "--to", "8", "--steps", "4", "-c", str(cfg), "--no-plot",
                  "--json"]):
        res = runner.invoke(app, args)
        assert res.exit_code in (0, 3), res.output


def test_model_whose_stress_turns_negative_is_refused():
    text = SEED_TEXT.replace('model = "ogden"', 'model = "yeoh"').replace(
        'mu = ["29.54 kPa"]              # lists of equal length, one entry per term\nalpha = [1.615]',
        'C1 = "10 kPa"\nC2 = "-2 kPa"\nC3 = "0 kPa"')
    with pytest.raises(ConfigError, match="stress is not positive at stretch"):
        parse_config(tomllib.loads(text), "y.toml")


def test_other_models_load():
    nh = SEED_TEXT.replace('model = "ogden"', 'model = "neo_hookean"').replace('alpha = [1.615]\n', "")
    assert parse_config(tomllib.loads(nh)).material.model == "neo_hookean"
    gent = SEED_TEXT.replace('model = "ogden"', 'model = "gent"').replace('alpha = [1.615]', "Jlim = 100")
    assert parse_config(tomllib.loads(gent)).material.parameters["Jlim"] == 100


BAD = [
    ("misspelt key", ("lambda_m = 4.0", "lamda_m = 4.0"), "cycle.lamda_m: unknown key (did you mean lambda_m?)"),
    ("misspelt table", ("[geometry]", "[geometri]"), "geometri: unknown key (did you mean geometry?)"),
    ("wrong dimension", ('L1 = "40 mm"', 'L1 = "40 kPa"'), "geometry.L1: '40 kPa' is not a length"),
    ("a stretch with a unit", ("lambda_m = 4.0", 'lambda_m = "4 mm"'),
     "cycle.lambda_m: '4 mm' is not a pure number (a stretch or a ratio has no unit)"),
    ("unknown unit", ('L1 = "40 mm"', 'L1 = "40 furlongz"'), "geometry.L1: '40 furlongz' is not a number with a known unit"),
    ("wrong type", ("lambda_m = 4.0", "lambda_m = true"), "cycle.lambda_m:"),
    ("missing key", ('L3 = "1 mm"', ""), "geometry.L3: missing"),
    ("negative modulus", ('mu = ["29.54 kPa"]', 'mu = ["-29.54 kPa"]'), "material.mu.0/alpha.0"),
    ("unequal lists", ("alpha = [1.615]", "alpha = [1.615, 2.0]"), "lists of unequal length"),
    ("lambda_m below lambda_min", ("lambda_m = 4.0", "lambda_m = 0.9"), "cycle.lambda_m: must exceed lambda_min"),
    ("negative voltage", ('phi_in = "1 kV"', 'phi_in = "-1 kV"'), "cycle.phi_in: must be positive"),
    ("phi_out below phi_in", ('# phi_out = "5 kV"', 'phi_out = "0.5 kV"'), "cycle.phi_out: must exceed phi_in"),
    ("zero permittivity", ('permittivity = "4.832e-11 F/m"', "permittivity = 0"), "material.permittivity: must be positive"),
    ("negative thickness", ('L3 = "1 mm"', 'L3 = "-1 mm"'), "geometry.L3: must be positive"),
    ("breakdown not positive", ("16.4]", "-30.0]"), "material.breakdown.coefficients: the breakdown field is not positive"),
    ("unknown model", ('model = "ogden"', 'model = "ogdn"'), "material.model: 'ogdn' is not one of"),
    ("bad breakdown unit", ('unit = "MV/m"', 'unit = "kPa"'), "material.breakdown.unit: 'kPa' is not a unit of electric field"),
    ("safety below one", ("breakdown_safety = 1.0", "breakdown_safety = 0.5"), "cycle.breakdown_safety: must be at least 1"),
    ("both permittivities", ('permittivity = "4.832e-11 F/m"', 'permittivity = "4.832e-11 F/m"\nrelative_permittivity = 5'),
     "give exactly one of permittivity or relative_permittivity"),
    ("permittivity unit", ('permittivity = "4.832e-11 F/m"', 'permittivity = "4.8 kV"'), "'4.8 kV' is not a permittivity"),
    ("parameter of another model", ('model = "ogden"', 'model = "gent"'), "material.alpha: not a parameter of the gent model"),
]


@pytest.mark.parametrize("what, edit, expected", BAD, ids=[b[0] for b in BAD])
def test_bad_configs_give_one_clear_line(what, edit, expected):
    old, new = edit
    assert old in SEED_TEXT
    with pytest.raises(ConfigError) as exc:
        parse_config(tomllib.loads(SEED_TEXT.replace(old, new)), "design.toml")
    msg = str(exc.value)
    assert msg.startswith("design.toml: ")
    assert expected in msg
    assert "\n" not in msg


def test_gent_needs_jlim():
    gent = SEED_TEXT.replace('model = "ogden"', 'model = "gent"').replace("alpha = [1.615]", "")
    with pytest.raises(ConfigError, match="material.Jlim: missing"):
        parse_config(tomllib.loads(gent), "g.toml")


def test_gent_film_locking_before_lambda_m():
    gent = SEED_TEXT.replace('model = "ogden"', 'model = "gent"').replace("alpha = [1.615]", "Jlim = 10")
    with pytest.raises(ConfigError, match="locks at stretch"):
        parse_config(tomllib.loads(gent), "g.toml")


def test_malformed_toml_names_line_and_column(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[cycle]\nlambda_m = = 4\n")
    with pytest.raises(ConfigError) as exc:
        Design.load(p)
    assert str(exc.value).startswith(f"{p}: invalid TOML")
    assert "line 2" in str(exc.value)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        Design.load(tmp_path / "nope.toml")


def test_unit_factors_are_remembered_on_disk(tmp_path, monkeypatch):
    from degcli import units

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    units._scale_cache.cache_clear()
    units._parse_string.cache_clear()
    assert units.parse_quantity("40 mm", "length") == pytest.approx(0.04)
    assert list((tmp_path / "deg").iterdir())
    # a new process: the factor comes from the file, pint is not asked
    units._scale_cache.cache_clear()
    units._parse_string.cache_clear()
    monkeypatch.setattr(units, "_pint_scale", lambda *a: pytest.fail("pint asked again"))
    assert units.parse_quantity("40 mm", "length") == pytest.approx(0.04)
    units._scale_cache.cache_clear()
    units._parse_string.cache_clear()


def test_an_edited_unit_cache_is_ignored_and_rebuilt(tmp_path, monkeypatch):
    """A scale changed by hand in the cache (voltage|kV from 1000 to 5) would change every result silently:
    the file carries a check, and one that fails it is not trusted."""
    import json
    import subprocess
    import sys

    from degcli import units

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    for clear in (units._scale_cache.cache_clear, units._parse_string.cache_clear):
        clear()
    assert units.parse_quantity("1 kV", "voltage") == pytest.approx(1000.0)
    (path,) = (tmp_path / "deg").iterdir()
    data = json.loads(path.read_text())
    data["scales"]["voltage|kV"] = 5.0
    path.write_text(json.dumps(data))
    for clear in (units._scale_cache.cache_clear, units._parse_string.cache_clear):
        clear()
    assert units.parse_quantity("1 kV", "voltage") == pytest.approx(1000.0)
    assert json.loads(path.read_text())["scales"]["voltage|kV"] == 1000.0  # rebuilt
    for clear in (units._scale_cache.cache_clear, units._parse_string.cache_clear):
        clear()
    # the same through the tool: the seed cycle's harvest is the seed's, from a corrupted cache
    data["scales"]["voltage|kV"] = 5.0
    path.write_text(json.dumps(data))
    out = subprocess.run([sys.executable, "-m", "degcli", "cycle", "run", "--json"], capture_output=True,
                         text=True, env={**__import__("os").environ, "XDG_CACHE_HOME": str(tmp_path)})
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["energy_J"]["harvested"] == pytest.approx(0.2195, rel=1e-3)


GENT_COMPRESSED = [('model = "ogden"', 'model = "gent"'), ('mu = ["29.54 kPa"]', 'mu = "20 kPa"\nJlim = 30'),
                   ("alpha = [1.615]\n", ""), ("lambda_m = 4.0", "lambda_m = 3.0")]


@pytest.mark.parametrize("lambda_min", ["0.1", "0.9", "0.999"])
def test_a_compressed_start_is_refused_not_a_nan_cycle(tmp_path, lambda_min):
    """A membrane carries no compression (and a Gent film at lambda_min = 0.1 is past its locking stretch in
    compression): one line naming cycle.lambda_min and the least valid value, exit 1, no NaN table."""
    p = write_seed_config(tmp_path, "gent", GENT_COMPRESSED + [("lambda_min = 1.0", f"lambda_min = {lambda_min}")])
    with pytest.raises(ConfigError, match=r"cycle\.lambda_min: the film is compressed in plane.*at least 1$"):
        Design.load(p)
    from typer.testing import CliRunner

    from degcli.cli.main import app

    res = CliRunner().invoke(app, ["cycle", "run", str(p), "--json"])
    assert res.exit_code == 1 and res.stdout == "" and "nan" not in res.output.lower()


def test_a_pure_shear_strip_below_stretch_1_is_taut_down_to_its_slack_stretch(tmp_path):
    """Held wide (lambda2 = 3), a strip is still in tension along 1 down to lambda1 = 1/sqrt(3) (neo-Hookean
    like Gent at small strain): a start at 0.6 is a valid design, 0.5 is not."""
    base = GENT_COMPRESSED + [("lambda_m = 3.0", 'lambda_m = 3.0\nloading = "pure_shear"\ntransverse_stretch = 3')]
    ok = write_seed_config(tmp_path, "ok", base + [("lambda_min = 1.0", "lambda_min = 0.6")])
    assert Design.load(ok)
    bad = write_seed_config(tmp_path, "bad", base + [("lambda_min = 1.0", "lambda_min = 0.5")])
    with pytest.raises(ConfigError, match=r"at least 0\.57"):
        Design.load(bad)


def test_every_parameter_of_the_table_is_a_schema_value_that_replace_writes_and_the_core_reads():
    """The parameter table is derived from the schema's markers and the model registry: each path of it
    can be set, reads back, and reaches the core (a batch built from an override equals one from the
    edited design)."""
    import numpy as np

    root = Path(__file__).resolve().parents[1] / "configs"
    designs = [Design.load(root / "vhb4910_viscoelastic.toml"),
               Design.load(root / "vhb4910.toml").replace(loading="pure_shear", transverse_stretch=1.5)]
    for design in designs:
        values = design.values()
        for path, value in values.items():
            if not np.isfinite(value) or path == "cycle.timing.period":  # unset; the period is the frequency's
                continue
            new = value * 1.001 if value else 1e-3
            try:
                edited = design.replace(**{path: new})
            except ConfigError:
                continue  # a value the design does not accept there (e.g. a breakdown field turning negative)
            assert edited.values()[path] == pytest.approx(new, rel=1e-12), path
            m1, s1 = edited.batch()
            m2, s2 = design.batch(1, {path: np.array([new])})
            assert repr(m1) == repr(m2) and repr(s1) == repr(s2), path
    assert "cycle.transverse_stretch" not in Design.load(root / "vhb4910.toml").values()
    assert designs[0].values()["cycle.timing.period"] == pytest.approx(1 / designs[0].values()["cycle.timing.frequency"])


@pytest.mark.parametrize("table, key, value, message", [
    ("material", "mu", [1e4, 2e4], None),  # an Ogden list of two terms needs two alphas: named either way
    ("material.breakdown", "stretch_range", [3.0, 2.0], "material.breakdown.stretch_range: need 0 < low < high"),
    ("material.breakdown", "coefficients", [float("nan"), 1.0], "material.breakdown.coefficients.0"),
    ("material", "relative_permittivity", -3.0, "material.relative_permittivity"),  # (permittivity dropped)
    ("material", "density", "-5 kg/m^3", "material.density"),
    ("material", "rupture_stretch", 0.9, "material.rupture_stretch: must exceed 1"),
    ("material", "fitted_stretch_range", [2.0, 1.0], "material.fitted_stretch_range: need 0 < low < high"),
    ("material", "parameters", {"mu": 1.0}, "material.parameters: unknown key"),
    ("material.viscoelastic", "shear_moduli", ["1 kPa"] * 13, "material.viscoelastic.shear_moduli: at most 12"),
    ("material.viscoelastic", "relaxation_times", ["1 s"] * 2, "material.viscoelastic.relaxation_times: 2 given"),
    ("material.leakage", "field_scale", "-1 MV/m", "material.leakage.field_scale"),
    ("cycle", "lambda_min", -1.0, "cycle.lambda_min"),
    ("cycle", "phi_out", "-1 kV", "cycle.phi_out"),
    ("cycle.timing", "period", "-2 s", "cycle.timing.period"),
    ("cycle.timing", "stretch_fraction", 1.5, "cycle.timing.stretch_fraction"),
    ("geometry", "radius", "20 mm", "geometry.radius: a sheet has no radius"),
])
def test_every_bad_value_of_a_table_is_one_line_naming_its_key(table, key, value, message):
    import copy

    from degcli.presets import apply_preset

    data = tomllib.loads((Path(__file__).resolve().parents[1] / "configs" / "vhb4910_viscoelastic.toml").read_text())
    data = copy.deepcopy(apply_preset(data, "x.toml"))  # the preset's keys written out, to be edited
    if table == "material.leakage":
        data["material"]["leakage"] = {"sigma_0": "1e-14 S/m", "field_scale": "40 MV/m"}
    if key == "relative_permittivity":
        data["material"].pop("permittivity", None)
    if key == "period":
        data["cycle"]["timing"].pop("frequency", None)
    if key == "shear_moduli":
        data["material"]["viscoelastic"]["relaxation_times"] = ["1 s"] * len(value)
    node = data
    for part in table.split("."):
        node = node.setdefault(part, {})
    node[key] = value
    with pytest.raises(ConfigError) as err:
        parse_config(data, "x.toml")
    text = str(err.value)
    assert text.startswith("x.toml: ") and "\n" not in text and len(text) < 260, text
    assert (message or f"material.{key}") in text or (message is None and "material." in text), text


def test_a_swept_period_sets_the_frequency_and_a_scalar_reads_as_its_list_form():
    """cycle.period swept in time is the frequency's reciprocal per design (as replace says); a scalar
    parameter answers to its list form (``geometry.L3.0``), and an override the table lacks is refused."""
    design = Design.load(Path(__file__).resolve().parents[1] / "configs" / "vhb4910_viscoelastic.toml")
    m, spec = design.batch(2, {"cycle.timing.period": np.array([1.0, 4.0])})
    assert spec.frequency_Hz.tolist() == [1.0, 0.25]
    one = design.replace(period="4 s").batch()[1]
    assert float(np.ravel(one.frequency_Hz)[0]) == 0.25
    assert design.resolve("geometry.L3.0") == "geometry.L3"
    with pytest.raises(KeyError):
        design.batch(1, {"geometry.L4": np.array([1.0])})
    assert repr(design).startswith("Design('vhb4910_viscoelastic'") and design.geometry == "sheet"
