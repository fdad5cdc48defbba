"""What every cycle run in time shares (a shape's form in time subclasses :class:`InTime` beside its
elastic class and gives ``_one_cycle``): the periodic steady state, the first cycle from a relaxed film,
the energies dissipated, the balance with dissipation, the legs sampled in time, the designs that
dissipate nothing (the elastic engine's cycle, exactly), the columns and document keys."""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from .. import limits
from ..membrane import Membrane
from ..rate import DEFAULT_STEPS, branches_of, cycle_ramps, cycles_to_steady_state, leakage_of, periodic_steady_state
from .base import SHAPES, CycleResult, CycleSpec, batch_size

#: batches up to this size compute the first cycle from a relaxed film with the steady one (in one batch,
#: almost free where the per-step overhead dominates); larger ones when it is first asked for
FIRST_CYCLE_ALONG_UP_TO = 16


def constant_leg(leg, stress_Pa):
    """An instantaneous leg (priming, discharge) with the branches' stress it carries, constant along it [Pa]."""
    return replace(leg, stress_offset=lambda points, idx: (stress_Pa if idx is None else
                                                           stress_Pa[np.atleast_1d(idx)])[None, :])


def stored_change_J(membrane: Membrane, branches, lam, e_start, e_end):
    """V0 times the change of the branches' stored energy at stretch lam from e_start to e_end [J]."""
    if not branches.count:
        return np.zeros(np.size(lam))
    return membrane.volume_m3 * (branches.strain_energy(lam, e_end) - branches.strain_energy(lam, e_start))


@dataclass(frozen=True)
class InTime(CycleResult):
    """A cycle run in time. Beside the elastic shape's fields (per design):

    viscous_J, leakage_J: energy dissipated per cycle [J]; stored_change_J: V0 times the change of the
    branches' stored energy over the cycle [J] (zero at the steady state);
    state_stress_offset_Pa: the branches' stress at each state [Pa]; series: the legs run in time, sampled
    (``core.rate.Series``); start_log_xi: ln of the viscous stretches at a (n, branches);
    steady_found, steady_change, steady_iterations, cycles_to_steady: the periodic steady state (found,
    the last change of ln xi over a cycle, the solver's iterations, the cycles a relaxed film takes to
    reach it); steps: time steps per leg. ``first_cycle``: the first cycle from a relaxed, uncharged film.
    """

    viscous_J: np.ndarray = None
    leakage_J: np.ndarray = None
    stored_change_J: np.ndarray = None
    state_stress_offset_Pa: dict = None
    series: tuple = None
    start_log_xi: np.ndarray = None
    steady_found: np.ndarray = None
    steady_change: np.ndarray = None
    steady_iterations: np.ndarray = None
    cycles_to_steady: np.ndarray = None
    steps: int = DEFAULT_STEPS

    @classmethod
    def run(cls, membrane: Membrane, spec: CycleSpec, steps: int = DEFAULT_STEPS) -> "InTime":
        n = batch_size(membrane, spec)
        spec = spec.broadcast(n)
        branches, leakage = branches_of(membrane, n), leakage_of(membrane, n)
        ramps = cycle_ramps(spec, n)
        relaxed = np.log(spec.lambda_min)[:, None] * np.ones((n, branches.count))
        steady = periodic_steady_state(branches, ramps, relaxed, steps)
        together = n <= FIRST_CYCLE_ALONG_UP_TO
        if together:  # the steady and the first cycle as one batch of 2n: about the cost of one for small n
            twice = np.concatenate([np.arange(n), np.arange(n)])
            m2, s2 = membrane.take(twice), spec.take(twice)
            both = cls._one_cycle(m2, s2, branches_of(m2, 2 * n), leakage_of(m2, 2 * n), cycle_ramps(s2, 2 * n),
                                  np.concatenate([steady.e, relaxed]), steps)
            main, first = both.take(np.arange(n)), both.take(np.arange(n, 2 * n))
            main, first = replace(main, membrane=membrane, spec=spec), replace(first, membrane=membrane, spec=spec)
        else:
            main = cls._one_cycle(membrane, spec, branches, leakage, ramps, steady.e, steps)
        to_steady = cycles_to_steady_state(relaxed, steady)
        main = replace(main, steady_found=steady.found, steady_change=steady.change,
                       steady_iterations=np.full(n, steady.iterations), cycles_to_steady=to_steady, steps=steps)
        main = main._exact_where_elastic()
        if together:
            main.__dict__["first_cycle"] = main._as_first_cycle(first)  # what the cached_property would hold
        return main

    def _as_first_cycle(self, first: "InTime") -> "InTime":
        """The first cycle of this film as a result of its own: the film's approach to its steady state
        (found, iterations, cycles to it) as this cycle's, exact where elastic, its own first cycle."""
        first = replace(first, steady_found=self.steady_found, steady_change=self.steady_change,
                        steady_iterations=self.steady_iterations, cycles_to_steady=self.cycles_to_steady,
                        steps=self.steps)._exact_where_elastic()
        first.__dict__["first_cycle"] = first
        return first

    def _exact_where_elastic(self) -> "InTime":
        """The cycle with the designs whose film dissipates nothing given the elastic engine's, exactly."""
        elastic = np.flatnonzero(~np.broadcast_to(self.membrane.dissipative, (self.size,)))
        return self._with_elastic_rows(elastic) if elastic.size else self

    def _with_elastic_rows(self, rows: np.ndarray) -> "InTime":
        """Rows of the batch whose film dissipates nothing, replaced by the elastic engine's cycle (states,
        events and energies exact)."""
        el = SHAPES[self.shape].run(self.membrane.take(rows), self.spec.take(rows))

        def put(arr, values):
            out = np.array(arr, copy=True)
            out[rows] = values
            return out

        stretch = {k: put(v, el.stretch[k]) for k, v in self.stretch.items()}
        displacement = {k: put(v, el.displacement[k]) for k, v in self.displacement.items()}
        if rows.size == self.size:  # the whole batch: the elastic legs themselves, exact paths included
            legs = el.legs
        else:
            legs = tuple(replace(leg, mechanical_work_J=put(leg.mechanical_work_J, e.mechanical_work_J),
                                 electrical_work_J=put(leg.electrical_work_J, e.electrical_work_J))
                         for leg, e in zip(self.legs, el.legs))
        extra = {k: put(getattr(self, k), getattr(el, k)) for k in ("event", "started_outside") if hasattr(el, k)}
        return replace(self, stretch=stretch, displacement=displacement, legs=legs, **extra)

    # --- energies [J] and rates -----------------------------------------------------------
    @property
    def dissipated_viscous_J(self):
        return self.viscous_J

    @property
    def dissipated_leakage_J(self):
        return self.leakage_J

    @property
    def balance_residual(self):
        """(mechanical net + electrical net - stored change - dissipated) / (sum of |terms|) [-]."""
        terms = [leg.mechanical_work_J for leg in self.legs] + [leg.electrical_work_J for leg in self.legs]
        scale = sum(np.abs(t) for t in terms) + self.viscous_J + self.leakage_J + np.abs(self.stored_change_J)
        net = self.mechanical_net_J + self.electrical_net_J - self.stored_change_J - self.viscous_J - self.leakage_J
        return net / np.where(scale > 0, scale, 1.0)

    @cached_property
    def first_cycle(self) -> "InTime":
        """The first cycle from a relaxed, uncharged film (computed when first asked for)."""
        n = self.size
        branches, leakage = branches_of(self.membrane, n), leakage_of(self.membrane, n)
        relaxed = np.log(self.spec.lambda_min)[:, None] * np.ones((n, branches.count))
        first = self._one_cycle(self.membrane, self.spec, branches, leakage, cycle_ramps(self.spec, n), relaxed,
                                self.steps)
        return self._as_first_cycle(first)

    @cached_property
    def elastic_reference(self) -> CycleResult:
        """The same design cycled infinitely slowly (W_eq alone, no leakage): the elastic engine's cycle."""
        return SHAPES[self.shape].run(self.membrane.elastic(), self.spec)

    def stress_offset_Pa(self, state, idx=None):
        offset = self.state_stress_offset_Pa[state]
        return offset if idx is None else np.asarray(offset)[idx]

    def energy_items(self):
        items = super().energy_items()
        tail = {k: items.pop(k) for k in ("harvested", "harvested_ideal") if k in items}
        items["dissipated_viscous"] = ("dissipated in the viscoelastic branches", self.viscous_J)
        items["dissipated_leakage"] = ("dissipated by leakage through the film", self.leakage_J)
        items.update(tail)
        return items

    # --- what the tables, the JSON and the sweeps add --------------------------------------
    @property
    def slack_without_charge(self):
        """Per design: the film goes slack at some time with no charge on it (s_eq + branches < s_min at
        D = 0), at state a or during the relaxation: the branches lag behind a fast return."""
        s_min = self.spec.min_stress_Pa
        out = self.membrane.material.stress(self.stretch["a"]) + self.state_stress_offset_Pa["a"] < s_min * (
            1.0 - limits.BOUNDARY_RTOL) - 1e-12
        for series in self.series[1:]:
            s0 = self.membrane.material.stress(series.lam) + series.branch_stress
            out = out | np.any(s0 < s_min - 1e-9 * np.abs(s_min) - 1e-12, axis=0)
        return out

    def summary_columns(self):
        cols = super().summary_columns()
        if "states.c.tension_margin_Pa" in cols:
            cols["states.c.tension_margin_Pa"] = cols["states.c.tension_margin_Pa"] + self.state_stress_offset_Pa["c"]
        return {**cols,
                "energy_J.dissipated_viscous": self.viscous_J,
                "energy_J.dissipated_leakage": self.leakage_J,
                "efficiency": self.efficiency,
                "power_W": self.power_W,
                "frequency_Hz": self.frequency_Hz,
                "cycles_to_steady_state": self.cycles_to_steady,
                "steady_state_found": self.steady_found,
                "slack_without_charge": self.slack_without_charge}

    def document_extras(self, i: int = 0):
        out = super().document_extras(i)
        out["steady_state"] = {"found": bool(self.steady_found[i]), "change": float(self.steady_change[i]),
                               "iterations": int(self.steady_iterations[i]),
                               "viscous_stretch_at_a": [float(x) for x in np.exp(self.start_log_xi[i])]}
        out["slack_without_charge"] = bool(self.slack_without_charge[i])
        return out

    def take(self, idx) -> "InTime":
        idx = np.atleast_1d(idx)
        base = CycleResult.take(replace(self, series=None, state_stress_offset_Pa=None, start_log_xi=None), idx)
        series = tuple(replace(s, t=s.t[:, idx], lam=s.lam[:, idx], D=s.D[:, idx],
                               branch_stress=s.branch_stress[:, idx], e_end=s.e_end[idx]) for s in self.series)
        return replace(base, series=series,
                       state_stress_offset_Pa={k: np.asarray(v)[idx] for k, v in self.state_stress_offset_Pa.items()},
                       start_log_xi=self.start_log_xi[idx])

    def time_series(self, i: int = 0) -> dict[str, np.ndarray]:
        """Design i over one cycle against time from a [s]: stretch, charge [C], voltage [V], nominal stress
        [Pa] (the instantaneous charging at b and the discharge at a are steps)."""
        m = self.membrane.take(np.array([i]))
        parts = []
        for k, s in enumerate(self.series):
            t, lam, D, sb = s.t[:, i], s.lam[:, i], s.D[:, i], s.branch_stress[:, i]
            parts.append((t, lam, D, sb))
            if k == 0:  # the charging at b
                D_c = self.displacement["c"][i]
                parts.append((t[-1:], lam[-1:], np.array([D_c]), sb[-1:]))
        t, lam, D, sb = parts[-1]
        parts.append((t[-1:], lam[-1:], np.zeros(1), sb[-1:]))  # the discharge at a
        t, lam, D, sb = (np.concatenate(x) for x in zip(*parts))
        stress = m.material.stress(lam) + sb - D**2 / (m.permittivity_F_per_m * lam**5)
        return {"time_s": t, "stretch": lam, "charge_C": m.charge(D) * np.ones_like(t),
                "voltage_V": m.voltage(lam, D) * np.ones_like(t), "nominal_stress_Pa": stress}

