"""The bundled material library and presets in configs."""

import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from degcli.cli.main import app
from degcli.config import ConfigError, load_config, parse_config
from degcli.presets import preset_material, preset_names

ROOT = Path(__file__).resolve().parents[1]
SEED = tomllib.loads((ROOT / "configs" / "vhb4910.toml").read_text())
runner = CliRunner()

PRESET_CONFIG = """
[material]
preset = "vhb4910"
{extra}
[geometry]
L1 = "40 mm"
L2 = "40 mm"
L3 = "1 mm"
[cycle]
lambda_m = 4.0
phi_in = "1 kV"
"""


def test_every_preset_has_its_source_and_date_and_validates():
    assert "vhb4910" in preset_names()
    for name in preset_names():
        m = preset_material(name)
        assert m.get("source") and m.get("added")
        cycle = dict(SEED["cycle"])
        for block in ("viscoelastic", "leakage"):  # parameters from other studies carry their own source
            if block in m:
                assert m[block].get("source"), (name, block)
                cycle["timing"] = {"frequency": "1 Hz"}
        parse_config({"material": m, "geometry": SEED["geometry"], "cycle": cycle}, name)


def test_preset_config_equals_the_seed(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text(PRESET_CONFIG.format(extra=""))
    cfg, _ = load_config(p)
    seed, _ = load_config()
    assert cfg.material.parameters == seed.material.parameters
    assert cfg.material.breakdown == seed.material.breakdown


def test_keys_beside_a_preset_override_it(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text(PRESET_CONFIG.format(extra='density = "960 kg/m^3"\nmodel = "neo_hookean"\nmu = "20 kPa"'))
    cfg, _ = load_config(p)
    assert cfg.material.model == "neo_hookean" and cfg.material.parameters == {"mu": 20000.0}
    assert cfg.material.density == 960.0
    assert cfg.material.permittivity == pytest.approx(4.832e-11)


def test_the_permittivity_given_the_other_way_beside_a_preset_replaces_it(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text(PRESET_CONFIG.format(extra="relative_permittivity = 4.7"))
    cfg, _ = load_config(p)
    assert cfg.material.permittivity is None and cfg.material.relative_permittivity == 4.7
    p.write_text(PRESET_CONFIG.format(extra='relative_permittivity = 4.7\npermittivity = "4e-11 F/m"'))
    with pytest.raises(ConfigError, match="give exactly one of permittivity or relative_permittivity"):
        load_config(p)


def test_unknown_preset(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text(PRESET_CONFIG.format(extra="").replace("vhb4910", "vhb491"))
    with pytest.raises(ConfigError, match=r"material.preset: unknown material preset 'vhb491' \(did you mean vhb4910\?\)"):
        load_config(p)


def test_materials_commands():
    res = runner.invoke(app, ["materials"])
    assert res.exit_code == 0 and "vhb4910" in res.stdout and "[material] preset" in res.stdout
    res = runner.invoke(app, ["materials", "show", "vhb4910"])
    assert res.exit_code == 0
    assert tomllib.loads(res.stdout)["material"]["alpha"] == [1.615]
    res = runner.invoke(app, ["materials", "show", "nope"])
    assert res.exit_code == 1 and "unknown material preset" in res.stderr
