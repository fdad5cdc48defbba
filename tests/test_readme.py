"""Every code block of the README and of the documentation's guides runs as written: the Python blocks are executed, every `deg` line of the
shell blocks is run (in a scratch folder holding the repository's configs, so that nothing is written into
the repository), and each must succeed. A block marked ``<!-- readme-test: skip (why) -->`` is not run (a
cluster, or millions of designs); usage lines with [OPTIONS] in brackets are synopses, not commands."""

import os
import re
import shlex
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: the README and the guides of the documentation site, whose commands a reader copies
PAGES = ["README.md", "docs/index.md", *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs" / "howto").glob("*.md")),
         "docs/reference/configuration.md"]
BLOCK = re.compile(r"(<!-- readme-test: skip[^>]*-->\s*\n)?```(\w*)\n(.*?)```", re.S)
BLOCKS = [(m.group(2), m.group(3), bool(m.group(1)), f"{page}:{text[:m.start()].count(chr(10)) + 1}")
          for page in PAGES for text in [(ROOT / page).read_text()] for m in BLOCK.finditer(text)]


def _commands(body: str):
    for line in body.splitlines():
        line = line.split("  #")[0].strip()  # a trailing comment
        if line.startswith("cd ") or (line.startswith("deg ") and " [" not in line and "CONFIG" not in line):
            yield line


@pytest.fixture(autouse=True)
def _keep_cwd():
    here = os.getcwd()
    yield
    os.chdir(here)


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    folder = tmp_path_factory.mktemp("readme")
    shutil.copytree(ROOT / "configs", folder / "configs")
    shutil.copy(ROOT / "configs" / "vhb4910.toml", folder / "design.toml")  # the README's placeholder config
    return folder


SHELL = [(lang, body, line) for lang, body, skip, line in BLOCKS if not skip and lang == "" and
         any(True for _ in _commands(body))]
PYTHON = [(body, line) for lang, body, skip, line in BLOCKS if not skip and lang == "python"]


def test_the_readme_has_blocks_to_run():
    assert len(SHELL) >= 10 and PYTHON


@pytest.mark.parametrize("lang, body, line", SHELL, ids=[b[2] for b in SHELL])
def test_every_deg_command_of_the_readme_runs(scratch, lang, body, line):
    import matplotlib
    from typer.testing import CliRunner

    from degcli.cli.main import app

    matplotlib.use("Agg")
    cwd = scratch
    for command in _commands(body):
        if command.startswith("cd "):
            cwd = cwd / command[3:].strip()
            continue
        os.chdir(cwd)  # (restored by the fixture below)
        res = CliRunner().invoke(app, shlex.split(command)[1:])
        assert res.exit_code in (0, 3), f"{line}: {command}\n{res.output[-800:]}"


@pytest.mark.parametrize("body, line", PYTHON, ids=[b[1] for b in PYTHON])
def test_every_python_block_of_the_readme_runs(scratch, body, line, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    monkeypatch.chdir(scratch)
    exec(compile(body, line, "exec"), {"__name__": "readme"})
