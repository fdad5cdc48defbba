"""Every figure of every command, checked as a reviewer would look at it (Agg backend, text extents): no
title, annotation or legend overlaps another, every text lies inside the figure, and every legend entry
names something in view."""

from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import degcli as deg  # noqa: E402
from degcli.design import Design  # noqa: E402
from degcli.present import figures as F  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"


def _boxes(fig):
    """(name, bbox) of the texts a reader reads as labels: titles, annotations, legends (in display units)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)  # figures are made outside pyplot: drawn as savefig would
    canvas.draw()
    r = canvas.get_renderer()
    out = []
    if fig._suptitle is not None and fig._suptitle.get_text():
        out.append(("suptitle", fig._suptitle.get_window_extent(r)))
    for leg in fig.legends:
        out.append(("figure legend", leg.get_window_extent(r)))
    for k, ax in enumerate(fig.axes):
        if ax.title.get_text():
            out.append((f"axes {k} title", ax.title.get_window_extent(r)))
        for t in ax.texts:
            if t.get_text().strip() and t.get_visible():
                out.append((f"axes {k} text {t.get_text().strip()!r}", t.get_window_extent(r)))
        leg = ax.get_legend()
        if leg is not None:
            out.append((f"axes {k} legend", leg.get_window_extent(r)))
    return out


def check_layout(fig, what):
    boxes = _boxes(fig)
    W, H = fig.bbox.width, fig.bbox.height
    for name, b in boxes:
        assert b.x0 >= -1 and b.y0 >= -1 and b.x1 <= W + 1 and b.y1 <= H + 1, f"{what}: {name} leaves the figure"
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            (n1, b1), (n2, b2) = boxes[i], boxes[j]
            if "legend" in n1 and "legend" in n2:
                continue
            inter = max(0.0, min(b1.x1, b2.x1) - max(b1.x0, b2.x0)) * max(0.0, min(b1.y1, b2.y1) - max(b1.y0, b2.y0))
            assert inter <= 0.02 * min(b1.width * b1.height, b2.width * b2.height) + 1e-9, \
                f"{what}: {n1} overlaps {n2}"
    for k, ax in enumerate(fig.axes):
        leg = ax.get_legend()
        if leg is None:
            continue
        handles, labels = ax.get_legend_handles_labels()
        shown = {t.get_text() for t in leg.get_texts()}
        for h, lab in zip(handles, labels):
            if lab in shown and hasattr(h, "get_data"):
                assert F.in_view(ax, h), f"{what}: legend entry {lab!r} draws nothing in view"


def _seed():
    return Design.load(CONFIGS / "vhb4910.toml")


@pytest.mark.parametrize("config", ["vhb4910.toml", "vhb4910_viscoelastic.toml", "pure_shear.toml"])
def test_the_cycle_figures(config):
    run = deg.run_cycle(Design.load(CONFIGS / config))
    check_layout(F.stress_stretch(run.result, title="t").figure, f"{config} stress_stretch")
    check_layout(F.voltage_charge(run.result, title="t").figure, f"{config} voltage_charge")
    check_layout(F.region(run.result, title="t"), f"{config} region")


def test_the_comparison_and_the_dead_load_figures():
    design = _seed()
    comparison = deg.compare(design)
    results = {shape: run.result for shape, run in comparison.runs.items()}
    for plane in ("stress", "voltage"):
        check_layout(F.compare(results, plane, title="vhb4910: cycle shapes").figure, f"compare {plane}")
    report = deg.check_limits(design, "2 N")
    fig = F.pull_in_figure(report.analysis, title="pull-in")
    check_layout(fig, "pull_in")
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any(lab.startswith("breakdown") for lab in labels)


def test_the_sweep_and_uncertainty_figures(tmp_path):
    from degcli.present.sweep_figures import sweep_1d, sweep_2d, sweep_scatter
    from degcli.sweeps import Sample, best_index, make_axis, run_sweep

    design = _seed()
    a1 = make_axis(design, "lambda_m", steps=12)
    a2 = make_axis(design, "phi_in", "0.5 kV", "6 kV", steps=12)
    cols = run_sweep(design, [a1, a2])
    check_layout(sweep_2d([a1, a2], cols, best_index(cols), title="sweep"), "sweep_2d")
    one = run_sweep(design, [a2])
    check_layout(sweep_1d(a2, one, best_index(one), title="sweep 1-D"), "sweep_1d")
    from degcli.sweeps import MemorySink, stream_sweep

    plan = Sample([a1, a2], 300, "lhs", 0)
    sink = MemorySink()
    stream_sweep(design, plan, [sink])
    c = sink.columns()
    check_layout(sweep_scatter([a1, a2], c, best_index(c), title="sample", sampled=True), "sample")
    from degcli.present.uq_figures import harvest_histogram, sensitivity_bars

    r = deg.uq(Design.load(CONFIGS / "vhb4910_uncertain.toml"), samples=256, sensitivity=True,
               sensitivity_samples=128)
    check_layout(harvest_histogram(r, "harvest"), "uq harvest")
    check_layout(sensitivity_bars(r, "sensitivity"), "uq sensitivity")
