"""Pages the documentation build generates (mkdocs-gen-files): the command-line reference from the typer
app, the gallery (each script of docs/gallery run, its figure saved beside its code) and the notebook's page
(docs/examples, jupytext percent format, run with its output and figure)."""

from __future__ import annotations

import contextlib
import io
import runpy
from pathlib import Path

import matplotlib
import matplotlib.figure

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import mkdocs_gen_files  # noqa: E402

DOCS = Path(__file__).resolve().parent


def _run(script: Path) -> tuple[str, list]:
    """Run a script as its reader would, from the repository's root: (what it printed, its figures)."""
    plt.close("all")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        names = runpy.run_path(str(script), run_name="__main__")
    figures = [plt.figure(n) for n in plt.get_fignums()]
    # deg's figures are made without pyplot (they never touch its state): those the script holds
    figures += [v for v in names.values() if isinstance(v, matplotlib.figure.Figure) and v not in figures]
    return out.getvalue(), figures


def _save(fig, path: str) -> None:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    with mkdocs_gen_files.open(path, "wb") as fh:
        fh.write(buffer.getvalue())


def cli_reference() -> None:
    import click
    import typer

    from degcli.cli.main import app

    root = typer.main.get_command(app)
    lines = ["# Command line", "", "Every command, as `deg COMMAND --help` prints it.", ""]

    def walk(cmd, path, parent):
        ctx = click.Context(cmd, info_name=path[-1], parent=parent)
        if path != ["deg"]:
            lines.extend([f"## {' '.join(path)}", "", "```", cmd.get_help(ctx).strip(), "```", ""])
        for name in sorted(getattr(cmd, "commands", {})):
            walk(cmd.commands[name], path + [name], ctx)

    with click.Context(root, info_name="deg") as top:
        lines.extend(["## deg", "", "```", root.get_help(top).strip(), "```", ""])
    walk(root, ["deg"], None)
    with mkdocs_gen_files.open("reference/cli.md", "w") as fh:
        fh.write("\n".join(lines))


def gallery() -> None:
    entries = []
    for script in sorted((DOCS / "gallery").glob("*.py")):
        source = script.read_text(encoding="utf-8")
        doc = source.split('"""')[1].strip().split("\n", 1)
        title, about = doc[0].strip(), (doc[1].strip() if len(doc) > 1 else "")
        code = source.split('"""', 2)[2].strip()
        printed, figures = _run(script)
        page = [f"# {title}", "", about, "", "```python", code, "```", ""]
        if printed.strip():
            page += ["It prints:", "", "```", printed.strip(), "```", ""]
        for k, fig in enumerate(figures):
            name = f"{script.stem}_{k}.png"
            _save(fig, f"gallery/{name}")
            page += [f"![{title}]({name})", ""]
        plt.close("all")
        with mkdocs_gen_files.open(f"gallery/{script.stem}.md", "w") as fh:
            fh.write("\n".join(page))
        entries.append(f"- [{title}]({script.stem}.md): {about.splitlines()[0] if about else ''}")
    with mkdocs_gen_files.open("gallery/index.md", "w") as fh:
        fh.write("\n".join(["# Gallery", "", "Short scripts on the public API, each run by the documentation "
                            "build (and by the tests) with the figure it draws. Run one from the repository's "
                            "root: `python docs/gallery/seed_cycle.py`.", ""] + entries) + "\n")


def notebook() -> None:
    """The jupytext notebook as a page: its markdown cells as text, its code cells as code, then what the
    whole notebook printed and drew."""
    script = DOCS / "examples" / "optimise_a_design.py"
    cells = script.read_text(encoding="utf-8").split("# %%")[1:]
    page = []
    for cell in cells:
        if cell.startswith(" [markdown]"):
            body = cell.split("\n", 1)[1]
            page.append("\n".join(line[2:] if line.startswith("# ") else line.lstrip("#") for line in
                                  body.strip().splitlines()))
        else:
            page.append("```python\n" + cell.strip() + "\n```")
    printed, figures = _run(script)
    page += ["## What it prints", "", "```", printed.strip(), "```"]
    for k, fig in enumerate(figures):
        _save(fig, f"examples/optimise_a_design_{k}.png")
        page.append(f"![the optimised cycle](optimise_a_design_{k}.png)")
    plt.close("all")
    page.append("The notebook is `docs/examples/optimise_a_design.py` (jupytext percent format: "
                "`jupytext --to notebook` makes the `.ipynb`).")
    with mkdocs_gen_files.open("examples/optimise_a_design.md", "w") as fh:
        fh.write("\n\n".join(page) + "\n")


cli_reference()
gallery()
notebook()
