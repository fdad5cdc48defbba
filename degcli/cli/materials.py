"""`deg materials`: the bundled material parameter sets."""

from __future__ import annotations

from typing import Annotated

import typer

from .common import console, esc, fail

app = typer.Typer(help="Bundled material parameter sets (use one in a config with material.preset = NAME).",
                  invoke_without_command=True, rich_markup_mode=None)


@app.callback()
def materials(ctx: typer.Context):
    """List the bundled material parameter sets."""
    if ctx.invoked_subcommand is not None:
        return
    from rich.table import Table

    from ..api import materials as bundled

    t = Table(title="Bundled materials", title_justify="left")
    for col in ("name", "material", "model", "added", "source"):
        t.add_column(col, overflow="fold")
    for m in bundled():
        t.add_row(*(esc(x) for x in (m["preset"], m.get("name", ""), m.get("model", ""), m.get("added", ""), m.get("source", ""))))
    console().print(t)
    console().print(esc('use one in a config with [material] preset = "NAME"; keys beside it override it'))


@app.command("show")
def show(name: Annotated[str, typer.Argument(help="Name of the set, as listed by `deg materials`.")]):
    """Print one set as TOML, ready to paste into a config."""
    from ..errors import ConfigError
    from ..api import material_toml

    try:
        typer.echo(material_toml(name), nl=False)
    except ConfigError as exc:
        fail(exc)
