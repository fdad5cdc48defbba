"""What every command shares: loading a config, one-line errors, output folders."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

CONFIG_HELP = "TOML config file (default: the bundled seed config, VHB 4910)."


#: the options of the library's parameters whose names differ from them (the others: ``--`` and the name with
#: dashes; an axis's own, ``start2``, takes its number: ``--from2``)
OPTIONS = {"margins": "--min-margin", "start": "--from", "stop": "--to", "param": "PARAM", "config": "CONFIG",
           "data": "DATA", "param2": "--and"}


def option(name: str) -> str:
    """The command-line option of a library parameter, as the messages of the command line name it."""
    if name in OPTIONS:
        return OPTIONS[name]
    base = name.rstrip("0123456789")
    return OPTIONS.get(base, "--" + base.replace("_", "-")) + name[len(base):]


def said(message) -> str:
    """A library message (str, Words or an exception) in the command line's words: its parameters as options."""
    from ..errors import worded

    return worded(message, option)


def fail(message, code: int = 1):
    """Print one line on stderr (a message or an exception, its parameters worded as options) and exit with
    code."""
    typer.echo(f"deg: error: {said(message)}", err=True)
    raise typer.Exit(code)


def warn(message):
    typer.echo(f"deg: warning: {said(message)}", err=True)


def load(config: Path | None):
    """The Design of a config file (the bundled seed when None), or exit 1 with its one-line error."""
    from ..errors import ConfigError
    from ..design import Design

    try:
        return Design.load(config)
    except ConfigError as exc:
        fail(exc)


def default_out_dir(name: str) -> Path:
    return Path("deg-out") / name


def out_dir_for(out: Path | None, name: str) -> Path:
    """The figure folder: --out, or deg-out/<config name>/; exit 1 if it is a file."""
    out_dir = out if out is not None else default_out_dir(name)
    if out_dir.exists() and not out_dir.is_dir():
        fail(f"--out: {out_dir} exists and is not a folder")
    return out_dir


def refuse_overwrite(path: Path, force: bool, what: str, folder_ok: bool = False):
    """Exit 1 when path exists and may not be replaced (no --force; at a terminal, ask). folder_ok: the
    output is itself a folder (a partitioned sweep), which may replace one."""
    if path.exists() and not force:
        if path.is_dir() and not folder_ok:
            fail(f"{what}: {path} is a folder")
        if is_terminal() and typer.confirm(f"{path} exists. Overwrite it?", default=False, err=True):
            return
        fail(f"{what}: {path} exists; pass --force to overwrite it")


def asking_to_replace(call, force: bool, outputs):
    """``call(force)`` (a library call that checks everything before any work and refuses to replace an
    existing output, ``OutputExists``); on a refusal, at a terminal, ask about each existing output of
    ``outputs`` ((path or None, option, folder_ok)) and call again allowed to replace them; else exit 1."""
    from ..errors import OutputExists

    try:
        return call(force)
    except OutputExists:
        for path, what, folder_ok in outputs:
            if path is not None and Path(path).exists():
                refuse_overwrite(Path(path), force, what, folder_ok=folder_ok)
        return call(True)


def progress_bar(total: int, what: str, enabled: bool = True):
    """A transient rich progress bar shown after half a second, as (callable(done), stop); a no-op when
    output is not a terminal."""
    import time

    if not enabled or not is_terminal():
        return None, lambda: None
    from rich.progress import Progress

    t0 = time.perf_counter()
    bar = Progress(transient=True)
    task = None

    def update(done, of=None):
        nonlocal task
        if task is None and time.perf_counter() - t0 > 0.5:
            bar.start()
            task = bar.add_task(what, total=of or total)
        if task is not None:
            bar.update(task, completed=done, total=of or total)

    return update, bar.stop


#: what `deg cycle run` and `deg limits` say of a cycle in time whose film goes slack with no charge on it
SLACK_WITHOUT_CHARGE = ("the film goes slack with no charge on it: its viscoelastic branches lag behind the "
                        "return (prestretch it, lambda_min > 1, or cycle slower)")


def esc(value) -> str:
    """Text from a config, a data file or a path, for a rich line: its brackets shown, not read as markup."""
    from rich.markup import escape

    return escape(str(value))


def console():
    from rich.console import Console

    return Console(highlight=False, soft_wrap=False, width=max(110, Console().width))


def is_terminal() -> bool:
    return sys.stdout.isatty()


def loading_phrase(doc: dict) -> str:
    """How a heading names a document's loading mode: nothing for the equal-biaxial film (the default)."""
    mode = doc.get("loading", "equibiaxial")
    if mode == "equibiaxial":
        return ""
    extra = f", lambda2 = {doc['transverse_stretch']:g}" if "transverse_stretch" in doc else ""
    return f", {mode.replace('_', ' ')}{extra}"
