"""The Cycle interface: what every cycle shape gives, whatever its legs.

A shape is one module: a :class:`CycleResult` subclass that names its states and declares its legs
from the leg vocabulary (``cycles.vocabulary``; ``cycles.quasi_static.Composed``), registered with
:func:`register_shape`; both engines run the declaration (``cycles.run``). A shape may instead give its
own :meth:`CycleResult.run` from the legs of ``core.legs`` (then it runs quasi-statically only). The cycle is a closed loop: leg k runs from state k to state k+1 (the last
leg back to the first state). Everything downstream (energies, the balance, the verdict,
margins, tables, JSON, figures, sweeps) reads the result through this interface:

- ``states``: the states on the cycle, in order, each a key and a label (``d_prime``, ``d'``);
- ``reference_states``: states reported beside it (the seed's ideal d);
- ``stretch`` / ``displacement``: per state key, arrays over the batch;
- ``legs``: the :class:`~degcli.core.legs.Leg` objects, with their work and their sampled paths;
- ``energy_items()``: the energies a table shows, key -> (description, values);
- ``summary_columns()``: the per-design columns a sweep writes besides the common ones;
- ``state_notes(i)``: facts about states for the tables (an event, a violated limit).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import cached_property
from typing import ClassVar

import numpy as np

from ..arrays import per_design
from ..legs import BoundaryLimits, Leg
from ..membrane import Membrane


@dataclass(frozen=True)
class CycleSpec:
    """The operating cycle, per design (arrays of shape (n,), or scalars).

    lambda_m: the largest stretch [-]; lambda_min: the relaxed stretch [-];
    phi_in_V: priming voltage [V]; phi_out_V: output voltage [V] (nan: none);
    breakdown_safety: E <= E_B / safety [-]; min_stress_Pa: loss of tension below it [Pa];
    force_control: the driver imposes the force, so instability (EMI) fails a design.
    frequency_Hz: cycles per second of a cycle run in time (nan: infinitely slow, the elastic engine);
    stretch_fraction: share of the period spent stretching a -> b [-]; cosine_profile: the stretch
    follows a half cosine in time on each leg instead of a straight line.
    """

    lambda_m: np.ndarray
    phi_in_V: np.ndarray
    lambda_min: np.ndarray = 1.0
    phi_out_V: np.ndarray = np.nan
    breakdown_safety: np.ndarray = 1.0
    min_stress_Pa: np.ndarray = 0.0
    force_control: np.ndarray = False
    frequency_Hz: np.ndarray = np.nan
    stretch_fraction: np.ndarray = 0.5
    cosine_profile: np.ndarray = False

    def broadcast(self, n: int) -> "CycleSpec":
        def b(f):
            dtype = bool if f.name in ("force_control", "cosine_profile") else float
            x = np.asarray(getattr(self, f.name), dtype)
            return per_design(x, n, dtype) if x.ndim <= 1 else np.broadcast_to(x, (n,)).copy()

        return CycleSpec(**{f.name: b(f) for f in fields(self)})

    def take(self, idx) -> "CycleSpec":
        def t(x):
            x = np.asarray(x)
            return x[idx] if x.ndim else x

        return CycleSpec(**{f.name: t(getattr(self, f.name)) for f in fields(self)})

    @property
    def bounds(self) -> BoundaryLimits:
        """The bounds of its relaxation: a new object each time (its arrays are the spec's own, which a caller may
        change in place; what the core finds of a BoundaryLimits is kept on it for the one computation)."""
        return BoundaryLimits(self.min_stress_Pa, self.breakdown_safety, self.phi_out_V, self.force_control)


#: samples per leg at which a cycle's peak voltage and true field are sought (:meth:`CycleResult.peaks`)
PEAK_POINTS = 2001


@dataclass(frozen=True)
class State:
    """A named state of a cycle: its key (JSON, columns) and its label (tables, figures)."""

    key: str
    label: str


def batch_size(membrane: Membrane, spec: CycleSpec) -> int:
    """The number of designs of a batch: the longest of the spec's and membrane's arrays."""
    n = max(np.size(getattr(spec, f.name)) for f in fields(spec))
    return max(n, membrane.batch_size)


@dataclass(frozen=True)
class CycleResult:
    """A batch of computed cycles of one shape. Arrays of shape (n,); energies are work done ON the
    film [J] unless named otherwise."""

    membrane: Membrane
    spec: CycleSpec
    stretch: dict
    displacement: dict
    legs: tuple[Leg, ...]

    #: registered name of the shape (``[cycle] shape``)
    shape = ""
    description = ""
    states: ClassVar[tuple[State, ...]] = ()
    reference_states: ClassVar[tuple[State, ...]] = ()
    #: cycle inputs (``[cycle]`` keys) the shape does not read: a config that sets one is warned, and
    #: a sweep or an optimisation of one is refused
    unused_inputs: ClassVar[frozenset[str]] = frozenset()

    @classmethod
    def run(cls, membrane: Membrane, spec: CycleSpec) -> "CycleResult":
        """Compute the cycle for every design of a batch (membrane and spec broadcast to (n,))."""
        raise NotImplementedError

    # --- structure ------------------------------------------------------------------
    @property
    def size(self) -> int:
        return int(np.size(self.stretch[self.states[0].key]))

    @classmethod
    def all_states(cls) -> tuple[State, ...]:
        return cls.states + cls.reference_states

    @classmethod
    def label(cls, key: str) -> str:
        return next(s.label for s in cls.all_states() if s.key == key)

    def leg_ends(self, k: int) -> tuple[State, State]:
        """The states a leg k starts and ends at."""
        return self.states[k], self.states[(k + 1) % len(self.states)]

    def leg_key(self, k: int) -> str:
        """The key of leg k (JSON): its states' keys joined, ``c_d_prime``."""
        a, b = self.leg_ends(k)
        return f"{a.key}_{b.key}"

    # --- energies [J] -----------------------------------------------------------------
    @property
    def mechanical_net_J(self):
        return sum(leg.mechanical_work_J for leg in self.legs)

    @property
    def electrical_net_J(self):
        return sum(leg.electrical_work_J for leg in self.legs)

    @property
    def harvested_J(self):
        """Harvested energy per cycle, -(sum of electrical work on the film) [J]: the enclosed area."""
        return -self.electrical_net_J

    @property
    def balance_residual(self):
        """(mechanical net + electrical net) / (sum of |leg energies|) [-]: zero for a closed cycle."""
        scale = sum(np.abs(leg.mechanical_work_J) + np.abs(leg.electrical_work_J) for leg in self.legs)
        return (self.mechanical_net_J + self.electrical_net_J) / np.where(scale > 0, scale, 1.0)

    @cached_property
    def envelope_J(self):
        """The most a cycle within the limits converts over the same stretches [J] (``core.envelope``)."""
        from ..envelope import envelope_energy_J

        return envelope_energy_J(self.membrane, self.spec)

    @property
    def fraction_of_envelope(self):
        """Harvested / envelope [-] (nan when the allowable region is empty)."""
        env = self.envelope_J
        return self.harvested_J / np.where(env > 0, env, np.nan)

    # --- rates (a cycle run at a frequency) ------------------------------------------------
    @property
    def frequency_Hz(self):
        """Cycles per second [Hz] (nan: infinitely slow)."""
        return np.broadcast_to(np.asarray(self.spec.frequency_Hz, float), (self.size,))

    @property
    def power_W(self):
        """Average power, harvested per cycle times the frequency [W] (nan when infinitely slow)."""
        return self.harvested_J * self.frequency_Hz

    @property
    def dissipated_viscous_J(self):
        """Energy dissipated in viscoelastic branches per cycle [J] (none in an elastic film)."""
        return np.zeros(self.size)

    @property
    def dissipated_leakage_J(self):
        """Energy dissipated by leakage through the film per cycle [J] (none in an insulating film)."""
        return np.zeros(self.size)

    @property
    def efficiency(self):
        """Electrical energy out (net) / mechanical work in (net) per cycle [-] (nan when no work goes in)."""
        w = self.mechanical_net_J
        return self.harvested_J / np.where(w > 0, w, np.nan)

    @property
    def harvested_J_per_m3(self):
        return self.harvested_J / self.membrane.volume_m3

    @property
    def harvested_J_per_g(self):
        """Per mass [J/g]; nan when no density is given."""
        return self.harvested_J / (self.membrane.mass_kg * 1e3)

    def energy_items(self) -> dict[str, tuple[str, np.ndarray]]:
        """The energies of the cycle's table: key -> (description, values [J]). By default each leg's
        work and the harvest; a shape overrides it with its own quantities."""
        out = {}
        for k, leg in enumerate(self.legs):
            a, b = self.leg_ends(k)
            out[f"mechanical_{self.leg_key(k)}"] = (f"mechanical work {a.label} -> {b.label} (on the film)",
                                                   leg.mechanical_work_J)
            out[f"electrical_{self.leg_key(k)}"] = (f"electrical work {a.label} -> {b.label} (on the film)",
                                                   leg.electrical_work_J)
        out["harvested"] = ("harvested (area enclosed)", self.harvested_J)
        return out

    def summary_columns(self) -> dict[str, np.ndarray]:
        """Per-design columns a sweep writes besides the common ones (shape-specific)."""
        return {}

    #: the summary column that names what ended the cycle's main leg (a sweep colours by it), if any
    event_column: ClassVar[str | None] = None

    def state_notes(self, i: int = 0) -> dict[str, tuple]:
        """Facts about states for the tables, state key -> (kind, data); wording is presentation's."""
        return {}

    def document_extras(self, i: int = 0) -> dict:
        """Keys of this shape's JSON document besides the common ones."""
        return {}

    # --- states -------------------------------------------------------------------------
    def state_film(self, state) -> Membrane:
        """The film a state is evaluated on: the batch's own (a free width in time traces its lambda2 along each
        leg, ``cycles.in_time``, and a state is on the film of the leg it is on)."""
        return self.membrane

    def leg_film(self, k: int) -> Membrane:
        """The film leg k is evaluated on (as :meth:`state_film`)."""
        return self.membrane

    def charge_C(self, state):
        return self.membrane.charge(self.displacement[state])

    def voltage_V(self, state):
        return self.state_film(state).voltage(self.stretch[state], self.displacement[state])

    def nominal_stress_Pa(self, state):
        return self.state_film(state).nominal_stress(self.stretch[state], self.displacement[state]) + self.stress_offset_Pa(state)

    def stress_offset_Pa(self, state, idx=None):
        """The stress a state carries besides s(lam, D) [Pa], of the designs ``idx`` (None: all): 0 for an
        elastic film (a rate-dependent cycle's viscoelastic branches)."""
        return 0.0

    def true_field_V_per_m(self, state):
        return self.state_film(state).true_field(self.stretch[state], self.displacement[state])

    def breakdown_field_V_per_m(self, state):
        return self.state_film(state).breakdown_field(self.stretch[state], self.displacement[state])

    def transverse_stretch(self, state):
        """lambda2 at a state [-]."""
        return self.state_film(state).transverse_stretch(self.stretch[state], self.displacement[state])

    def thickness_stretch(self, state):
        """lambda3 = 1 / (lambda1 lambda2) at a state [-]."""
        return self.state_film(state).thickness_stretch(self.stretch[state], self.displacement[state])

    def transverse_stress_Pa(self, state):
        """s2 at a state [Pa] (the branches' stress along 2 added)."""
        return self.state_film(state).transverse_stress(self.stretch[state], self.displacement[state]) + \
            self.transverse_offset_Pa(state)

    def transverse_offset_Pa(self, state, idx=None):
        """The stress a state carries along 2 besides s2(lam, D) [Pa] (equal-biaxially: as along 1)."""
        return self.stress_offset_Pa(state, idx)

    # --- a balloon's or a diaphragm's port (core.ports): the pressure and the volume --------
    def pressure_Pa(self, state):
        """The pressure that holds a balloon or a diaphragm at a state [Pa]: 2 V0 s / V'(lam), with the
        stress the state carries (its branches' too)."""
        from ..ports import pressure

        return pressure(self.membrane.port, self.stretch[state], self.nominal_stress_Pa(state))

    def volume_m3(self, state):
        """The enclosed (balloon) or displaced (diaphragm) volume at a state [m^3]."""
        return self.membrane.port.volume(self.stretch[state])

    @property
    def pressure_volume_work_J(self):
        """oint p dV over the cycle [J]: the mechanical work on the film, since p dV = V0 2 s dlam (MODEL.md
        section 10), so it equals the harvest plus what the film dissipates."""
        return self.mechanical_net_J

    # --- one design ---------------------------------------------------------------------
    def take(self, idx, **taken) -> "CycleResult":
        """Design(s) idx of the batch, as a batch (an int gives a batch of one). taken: fields a subclass has taken
        itself, as they are."""
        idx = np.atleast_1d(idx)

        def pick(v):
            if v is None:
                return None
            if isinstance(v, (Membrane, CycleSpec, Leg)):
                return v.take(idx)
            if isinstance(v, dict):
                return {k: pick(x) for k, x in v.items()}
            if isinstance(v, tuple):
                return tuple(pick(x) for x in v)
            v = np.asarray(v)
            return v[idx] if v.ndim else v

        return type(self)(**{f.name: taken[f.name] if f.name in taken else pick(getattr(self, f.name))
                             for f in fields(self)})

    def peaks(self, points: int = PEAK_POINTS) -> dict:
        """The highest voltage [V] and true field [V/m] of every design along its cycle (insulation and
        electronics are sized from them), with the leg (its index) and the stretch where each is reached:
        ``{"voltage_V": (values, legs, stretches), "true_field_V_per_m": (...)}``, arrays (n,). Legs are
        sampled at ``points`` (an instantaneous charging or discharge at its ends). nan, on leg -1, where a leg
        has no state (a free width at a voltage it cannot hold): its peak is not known."""
        n = self.size
        missing = np.zeros(n, bool)
        for key in self.displacement:  # (a state that is not there: the legs about it are not the cycle's either)
            missing |= np.broadcast_to(np.isnan(self.displacement[key]), (n,))
        best = {"voltage_V": [np.full(n, -np.inf), np.zeros(n, int), np.full(n, np.nan)],
                "true_field_V_per_m": [np.full(n, -np.inf), np.zeros(n, int), np.full(n, np.nan)]}
        cols = np.arange(n)
        for k, leg in enumerate(self.legs):
            lam, D = np.broadcast_arrays(*np.atleast_2d(*leg.sample(points)))
            lam = np.broadcast_to(lam, (lam.shape[0], n))
            D = np.broadcast_to(D, lam.shape)
            film = self.leg_film(k)
            missing |= np.isnan(D).any(axis=0)
            for key, values in (("voltage_V", film.voltage(lam, D)), ("true_field_V_per_m", film.true_field(lam, D))):
                values = np.abs(np.broadcast_to(values, lam.shape))
                j = np.argmax(values, axis=0)
                top = values[j, cols]
                higher = top > best[key][0]
                best[key][0] = np.where(higher, top, best[key][0])
                best[key][1] = np.where(higher, k, best[key][1])
                best[key][2] = np.where(higher, lam[j, cols], best[key][2])
        for v in best.values():
            v[0], v[1], v[2] = np.where(missing, np.nan, v[0]), np.where(missing, -1, v[1]), np.where(missing, np.nan, v[2])
        return {key: tuple(v) for key, v in best.items()}

    def paths(self, i: int = 0, points: int = 400) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The legs of design i sampled as (stretch, displacement) arrays of one dimension, by leg name."""
        out = {}
        for leg in self.legs:
            lam, D = leg.sample(points, np.array([i]))
            lam, D = np.broadcast_arrays(lam, D)
            out[leg.name] = (lam[:, 0].copy(), D[:, 0].copy())
        return out


#: Registered cycle shapes by name (each runs quasi-statically, and in time when composed of the leg vocabulary).
SHAPES: dict[str, type[CycleResult]] = {}


def register_shape(cls: type[CycleResult]) -> type[CycleResult]:
    """Register a shape (usable as a class decorator)."""
    SHAPES[cls.shape] = cls
    return cls


def unregister_shape(name: str) -> None:
    SHAPES.pop(name, None)


def runs_in_time(membrane: Membrane, spec: CycleSpec) -> bool:
    """Whether a batch runs in time: a frequency, and a film with viscoelastic branches or leakage (a
    design of it that dissipates nothing gets the elastic engine's cycle, exactly)."""
    return bool(np.any(np.isfinite(spec.frequency_Hz))) and (membrane.branches is not None
                                                             or membrane.leakage is not None)
