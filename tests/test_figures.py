"""Figures are checked by what they hold: curves, labels, titles (Agg backend)."""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from degcli.design import Design  # noqa: E402
from degcli.core.cycles import CycleSpec, run_seed_cycle  # noqa: E402
from degcli.present import figures  # noqa: E402

from conftest import make_membrane  # noqa: E402


@pytest.fixture(scope="module")
def seed_result():
    return run_seed_cycle(*Design.load().batch())


def _texts(ax):
    return [t.get_text() for t in ax.texts]


def test_stress_stretch_figure_content(seed_result):
    ax = figures.stress_stretch(seed_result, title="vhb4910: harvested")
    labels = [line.get_label() for line in ax.get_lines()]
    assert "cycle" in labels
    bd = [line for line in ax.get_lines() if line.get_label().startswith("breakdown")]
    assert len(bd) == 1 and bd[0].get_color() == "red" and bd[0].get_linestyle() == ":"
    assert any(lab.startswith("loss of tension") for lab in labels)
    for state in ("a", "b", "c", "d'"):
        assert state in _texts(ax)
    assert any(t.startswith(" d (ideal)") for t in _texts(ax))
    assert "[kPa]" in ax.get_ylabel() and "stretch" in ax.get_xlabel()
    assert ax.get_title() == "vhb4910: harvested"
    # the breakdown curve is the seed's eq. 20
    lam, s = bd[0].get_data()
    m = seed_result.membrane
    expected = (m.material.stress(lam) - m.permittivity_F_per_m * m.breakdown.field(lam) ** 2 / lam) / 1e3
    assert np.allclose(s, expected)
    # the ideal d lies far below the axes and is marked by an arrow at the edge
    assert seed_result.nominal_stress_Pa("d_ideal")[0] / 1e3 < ax.get_ylim()[0]


def test_voltage_charge_figure_content(seed_result):
    ax = figures.voltage_charge(seed_result, title="t")
    labels = [line.get_label() for line in ax.get_lines()]
    assert "cycle" in labels and "loss of tension, s = 0 kPa" in labels  # (as the stress plane names it)
    assert any(lab.startswith("breakdown") for lab in labels)
    assert "[kV]" in ax.get_ylabel() and "[uC]" in ax.get_xlabel()
    for state in ("a, b", "c", "d'"):
        assert state in _texts(ax)
    # the cycle passes through c = (Q_m, phi_in)
    cyc = [line for line in ax.get_lines() if line.get_color() == "tab:blue"]
    q = np.concatenate([line.get_xdata() for line in cyc])
    v = np.concatenate([line.get_ydata() for line in cyc])
    assert np.min(np.hypot(q - 19.79, v - 1.0)) < 1e-2


def test_output_voltage_line_when_phi_out_is_set():
    m = make_membrane()
    r = run_seed_cycle(m, CycleSpec(lambda_m=4.0, phi_in_V=1000.0, phi_out_V=5000.0))
    ax = figures.voltage_charge(r, title="t")
    out = [line for line in ax.get_lines() if line.get_label() == "output voltage phi_out"]
    assert out and np.allclose(out[0].get_ydata(), 5.0)
    ax2 = figures.stress_stretch(r, title="t")
    assert any(line.get_label().startswith("output voltage") for line in ax2.get_lines())


def test_limits_in_time_are_those_the_cycle_meets():
    """In time, the window at c counts the branches' stress there (the film is stiffer than the infinitely
    slow one: tension binds later, so breakdown binds, as row c of the margins says), and the region figure
    shows the elastic region only as a labelled reference, with the limits along the cycle in time."""
    from pathlib import Path

    import degcli as deg
    from degcli.design import Design
    from degcli.present.figures import region

    configs = Path(__file__).resolve().parents[1] / "configs"
    slow = deg.check_limits(Design.load(configs / "vhb4910.toml")).window
    report = deg.check_limits(Design.load(configs / "vhb4910_viscoelastic.toml"))
    w = report.window
    assert w.phi_in_max_tension_V > 1.1 * slow.phi_in_max_tension_V
    assert w.binding == "breakdown"
    fig = region(report.result, title="t")
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "allowable states of the infinitely slow film (reference)" in labels
    assert any(lab.startswith("breakdown along the cycle in time") for lab in labels)
    assert any(lab.startswith("loss of tension along the cycle in time") for lab in labels)
    top = max(float(np.max(line.get_ydata())) for line in fig.axes[0].get_lines() if line.get_label() == "cycle")
    assert fig.axes[0].get_ylim()[1] > top  # the cycle in time, stiffer than the region, is not cut off


def test_sweep_figures_draw_into_given_axes_on_log_scales_with_each_events_region():
    """deg.figures.sweep draws into the axes it is given (a pair for one parameter, one for a map), a log
    axis is drawn log, the regions of a map's events are outlined and named, and a third axis is refused."""
    import matplotlib.pyplot as plt

    import degcli as deg

    one = deg.sweep(Design.load(), "phi_in", "0.5 kV", "8 kV", steps=24, log=True)
    fig, pair = plt.subplots(2)
    try:
        assert deg.figures.sweep(one, ax=pair) is fig
        assert pair[1].get_xscale() == "log" and pair[1].get_xlabel() == "cycle.phi_in [V]"
        xs = pair[0].get_lines()[0].get_xdata()
        assert np.allclose(xs, one.columns["cycle.phi_in"], rtol=1e-12, atol=0)
        assert {"breakdown margin at c, E_B/(S E)"} <= {line.get_label() for line in pair[1].get_lines()}
    finally:
        plt.close(fig)

    # a breakdown safety of 2: d' comes by breakdown at high voltage, by loss of tension below it
    two = deg.sweep(Design.load().replace(breakdown_safety=2), [("lambda_m", 1.5, 6.0, 14, True),
                                                                ("phi_in", "0.3 kV", "8 kV", 12, True)])
    events = set(np.asarray(two.columns[two.event_column])[two.columns["within_limits"]].tolist())
    assert len(events) > 1  # the map names each region
    fig, ax = plt.subplots()
    try:
        assert deg.figures.sweep(two, ax=ax) is fig
        assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
        named = [t.get_text() for t in ax.texts]
        assert len(named) == len(events) and all(t.startswith("d' by ") for t in named)
        assert "boundary between events" in [line.get_label() for line in ax.get_lines()]
    finally:
        plt.close(fig)

    three = deg.sweep(Design.load(), ["lambda_m=2..4:3", "phi_in=1 kV..4 kV:3:log", "L3=0.5 mm..1 mm:2"])
    with pytest.raises(ValueError, match="one or two swept parameters"):
        deg.figures.sweep(three)
    from degcli.present.sweep_figures import sweep_scatter

    fig = sweep_scatter(three.axes, three.columns, three.best, "three")
    try:
        assert [a.get_xscale() for a in fig.axes] == ["linear", "log", "linear"]
        assert fig.axes[0].get_ylabel() == "harvested energy per cycle [J]"
    finally:
        plt.close(fig)


def test_a_region_figure_names_each_limit_once_in_both_planes():
    """The figure of both planes lists each limit once: the loss of tension and the clamped direction's are named
    alike in the (lambda, s) and (Q, phi) planes (a pure-shear strip, whose legend has both)."""
    from pathlib import Path

    from degcli.core.cycles import run_cycle

    d = Design.load(Path(__file__).resolve().parents[1] / "configs" / "pure_shear.toml")
    fig = figures.region(run_cycle(*d.batch(1), "seed"))
    labels = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert len(labels) == len(set(labels))
    assert [x for x in labels if "tension" in x] == ["loss of tension, s1 = 0 kPa"]
    assert [x for x in labels if "clamped" in x] == ["clamped direction slack, s2 = 0 kPa"]
