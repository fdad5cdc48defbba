"""How far one design's cycle is from failure, computed once: the margins at every state and the worst along
every leg, the operating window, pull-in (under an optional dead load) and the verdict (``deg limits``).
Presentation formats these objects; it computes none of them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import limits, margins
from .cycles import CycleResult
from .verdict import LegWorst, Violation, leg_worst, state_charge_held, verdict


@dataclass(frozen=True)
class StateMargins:
    """The margins at one named state: every limit's (:class:`~degcli.core.margins.Margins`, one design),
    the one closest to failure (``binding``) and the state's driven stretch."""

    margins: margins.Margins
    binding: str
    stretch: float


@dataclass(frozen=True)
class LimitsAnalysis:
    """The limits of design ``index`` of a result: per state key its :class:`StateMargins`, per leg key its
    :class:`~degcli.core.verdict.LegWorst`, the :class:`~degcli.core.margins.Window`, the
    :class:`~degcli.core.margins.PullIn` and the :class:`~degcli.core.verdict.Violation` records."""

    result: CycleResult
    index: int
    force_control: bool
    #: instability fails the design (force control, or a free width); else it is reported only
    instability_counts: bool
    states: dict[str, StateMargins]
    legs: dict[str, LegWorst]
    window: margins.Window
    pull_in: margins.PullIn
    violations: list[Violation]
    #: a balloon's or a diaphragm's uncharged pressure limit point (``core.ports.SnapThrough``); None for a sheet
    snap_through: object = None

    @property
    def within_limits(self) -> bool:
        return not self.violations

    @property
    def dead_load_N_per_edge(self) -> float:
        """The pull-in's dead load as a force per edge, s_P L2 L3 [N]."""
        m = self.result.membrane
        return self.pull_in.dead_stress_Pa * float(np.ravel(m.L2_m)[0]) * float(np.ravel(m.L3_m)[0])

    def pull_in_curve(self, points: int = 400) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The film's voltage-stretch curve under the dead load (voltage control): (stretch, voltage [V],
        the breakdown voltage [V] at those stretches, with the design's safety factor)."""
        one = np.array([self.index])
        m, spec = self.result.membrane.take(one), self.result.spec.take(one)
        lam, phi = margins.pull_in_curve(m, self.pull_in, points)
        return lam, phi, margins.breakdown_voltage(m, lam, float(np.ravel(spec.breakdown_safety)[0]))


def analyse_limits(result: CycleResult, i: int = 0, dead_stress_Pa: float = 0.0,
                   pressure_Pa: float | None = None) -> LimitsAnalysis:
    """The :class:`LimitsAnalysis` of design i of a result; pull-in under a dead load of nominal stress
    ``dead_stress_Pa`` (0: the free membrane), or for a balloon or a diaphragm under a held pressure
    ``pressure_Pa`` (None: no pressure)."""
    one = np.array([i])
    m, spec = result.membrane.take(one), result.spec.take(one)
    force = bool(np.ravel(spec.force_control)[0])
    instability = bool(limits.instability_counts(m, force))
    states = {}
    for k, s in enumerate(result.states):
        mg = margins.state_margins(result.state_film(s.key).take(one), result.stretch[s.key][one],
                                   result.displacement[s.key][one],
                                   spec.breakdown_safety, spec.min_stress_Pa, result.stress_offset_Pa(s.key, one),
                                   result.transverse_offset_Pa(s.key, one), force, state_charge_held(result, k))
        states[s.key] = StateMargins(mg, str(mg.binding(instability)[0]), float(np.ravel(result.stretch[s.key])[i]))
    worst = leg_worst(result, i)
    legs = {result.leg_key(k): worst[leg.name] for k, leg in enumerate(result.legs)}
    snap = None
    if m.port.pressure_driven:
        from .ports import snap_through

        snap = snap_through(m.port, m)
    if pressure_Pa is not None or m.port.pressure_driven:  # a balloon or a diaphragm: under its pressure (0: none)
        pull = margins.pressure_pull_in(m, 0.0 if pressure_Pa is None else pressure_Pa)
    else:
        pull = margins.pull_in(m, dead_stress_Pa=dead_stress_Pa)
    return LimitsAnalysis(result, i, force, instability, states, legs, margins.operating_window(result, i),
                          pull, verdict(result.take(one)).violations(0), snap)
