"""The documentation site builds strictly (a broken link, a missing page or a docstring mkdocstrings cannot
read fails it), and the build runs every gallery script and the notebook, whose figures land in the site."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_the_site_builds_strictly_with_its_gallery_notebook_and_references(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocs_gen_files")
    pytest.importorskip("mkdocstrings")
    site = tmp_path / "site"
    env = {**os.environ, "DISABLE_MKDOCS_2_WARNING": "true", "NO_MKDOCS_2_WARNING": "1", "MPLBACKEND": "Agg"}
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(site)], cwd=ROOT,
                         env=env, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-3000:]
    scripts = sorted(p.stem for p in (ROOT / "docs" / "gallery").glob("*.py"))
    assert len(scripts) >= 4
    for name in scripts:  # each script ran and its figure is on its page
        assert (site / "gallery" / f"{name}_0.png").stat().st_size > 10_000
        assert f'src="../{name}_0.png"' in (site / "gallery" / name / "index.html").read_text()
    notebook = (site / "examples" / "optimise_a_design" / "index.html").read_text()
    assert "binding" in notebook and (site / "examples" / "optimise_a_design_0.png").is_file()
    cli = (site / "reference" / "cli" / "index.html").read_text()
    for command in ("deg cycle run", "deg limits", "deg sweep", "deg optimize", "deg fit tensile", "deg uq"):
        assert command in cli
    api = (site / "reference" / "api" / "index.html").read_text()
    assert "fit_tensile" in api and "check_limits" in api and "ParameterError" in api
    assert not any(ROOT.joinpath("docs").rglob("*.png.tmp"))  # nothing written into the sources


def test_the_gallery_scripts_and_the_notebook_use_only_the_public_api():
    for script in [*(ROOT / "docs" / "gallery").glob("*.py"), *(ROOT / "docs" / "examples").glob("*.py")]:
        text = script.read_text()
        assert "import degcli as deg" in text and "from degcli" not in text and "degcli." not in text, script
