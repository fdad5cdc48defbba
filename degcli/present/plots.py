"""The figures of the public API (``deg.figures``): each draws into an optional matplotlib ``ax``
and never changes matplotlib's global state.

    fig, ax = plt.subplots()
    deg.figures.stress_stretch(run.result, ax=ax)
"""

from .figures import compare as _compare_plane
from .figures import pressure_volume, region, save_figure, stress_stretch, voltage_charge
from .sweep_figures import sweep_1d, sweep_2d


def sweep(table, ax=None, title=None):
    """The figure of a :class:`degcli.api.SweepResult`: harvest against one parameter (with its margins below;
    ax: a pair of axes), or a 2-D map (ax: one)."""
    event = table.event_column
    if len(table.axes) == 1:
        return sweep_1d(table.axes[0], table.columns, table.best, title, event, axes=ax)
    if len(table.axes) == 2:
        return sweep_2d(table.axes, table.columns, table.best, title, event, ax=ax)
    raise ValueError("a sweep figure shows one or two swept parameters")


def compare(comparison, plane: str = "stress", ax=None, title=None):
    """The figure of a :class:`degcli.api.Comparison` in one plane ("stress" or "voltage"): every shape's
    path over the allowable region."""
    return _compare_plane({k: r.result for k, r in comparison.runs.items()}, plane, ax=ax, title=title)


__all__ = ["compare", "stress_stretch", "voltage_charge", "pressure_volume", "region", "sweep", "sweep_1d", "sweep_2d", "save_figure"]
