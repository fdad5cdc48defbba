"""Electromechanics of a stretched membrane (MODEL.md sections 2 and 9).

A state is the driven stretch ``lam`` (lambda1) [-] and the nominal electric displacement
``D = Q / A0`` [C/m^2] (charge per *reference* electrode area); the loading mode
(``core.kinematics``) gives the transverse stretch and the areal stretch ``a = lambda1 lambda2``.
Everything follows from the free energy per unit reference volume

    F(lam, D) = W(lam, lambda2) + D**2 / (2 eps a**2)           [J/m^3]

    s1    = dF/dlambda1 = W_1 - D**2 / (eps a**2 lam)            nominal stress along 1 [Pa]
    s2    = dF/dlambda2 = W_2 - D**2 / (eps a**2 lambda2)        nominal stress along 2 [Pa]
    E_nom = dF/dD = D / (eps a**2) = phi / L3                   nominal field [V/m]
    E     = D / (eps a) = phi a / L3                            true field [V/m]
    C     = eps a**2 A0 / L3                                    capacitance [F]

Equal-biaxially (a = lam**2) these are s = s_mech - D**2 / (eps lam**5), E = D / (eps lam**2),
C = eps lam**4 A0 / L3. Arrays broadcast; the design axis of a batch is the last axis of ``lam``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .arrays import holds_designs
from .breakdown import BreakdownFit
from .kept import Kept
from .kinematics import EQUIBIAXIAL, Loading
from .materials import Hyperelastic
from .ports import SHEET, Port
from .viscoelastic import Branches, Leakage


def _a(x):
    return np.asarray(x, dtype=float)


#: the states' lambda2 a film with a free width remembers (``Membrane._l2``)
_TRANSVERSE_MEMO = 8


def _state_key(lam, D):
    """A cheap key of states (lam, D): their shapes and a few of their values (a hash of whole sweep-sized grids
    costs more than the root search it saves); what is kept under it holds the arrays themselves, compared in full
    (:func:`_same_states`)."""
    picks = []
    for x in (lam, D):
        flat = x.reshape(-1)
        picks.append(flat[np.linspace(0, flat.size - 1, min(flat.size, 16)).astype(np.intp)].tobytes())
    return lam.shape, D.shape, b"|".join(picks)


def _same_states(kept, lam, D):
    return kept is not None and np.array_equal(kept[0], lam, equal_nan=True) and \
        np.array_equal(kept[1], D, equal_nan=True)


@dataclass(frozen=True)
class Membrane:
    """A film: its material, permittivity, breakdown law and reference geometry.

    Every field may be a scalar or an array over a batch of designs (shape ``(n,)``).

    permittivity_F_per_m [F/m]; L1_m, L2_m, L3_m reference length, width, thickness [m];
    density_kg_per_m3 [kg/m^3] (nan when unknown); rupture_stretch [-] (inf when none).
    branches, leakage: its dissipation (``core.viscoelastic``), None for an elastic, insulating film.
    loading: how it is stretched (``core.kinematics``; equal-biaxial by default).
    port: how its driver does work on it (``core.ports``: a sheet by default; a balloon or a diaphragm is
    driven by a pressure, with L1 = L2 = the square root of its reference area).
    """

    material: Hyperelastic
    permittivity_F_per_m: np.ndarray
    breakdown: BreakdownFit
    L1_m: np.ndarray
    L2_m: np.ndarray
    L3_m: np.ndarray
    density_kg_per_m3: np.ndarray = np.nan
    rupture_stretch: np.ndarray = np.inf
    branches: "Branches | None" = None
    leakage: "Leakage | None" = None
    loading: Loading = EQUIBIAXIAL
    port: Port = SHEET

    # --- geometry ---------------------------------------------------------------
    @property
    def area_m2(self):
        """Reference electrode area A0 = L1 L2 [m^2]."""
        return self.L1_m * self.L2_m

    @property
    def volume_m3(self):
        """Reference volume V0 = L1 L2 L3 [m^3]."""
        return self.L1_m * self.L2_m * self.L3_m

    @property
    def mass_kg(self):
        """Film mass [kg] (nan when no density is given)."""
        return self.density_kg_per_m3 * self.volume_m3

    # --- state functions (lam: the driven stretch lambda1) ---------------------------------
    # In a free mode (uniaxial) lambda2 follows from s2 = 0 and moves with the charge: the functions of a
    # stretch alone take the state's D there too (``core.kinematics.NeedsCharge`` without it).
    def _l2(self, lam, D):
        L = self.loading
        if not L.free:
            return L.transverse_stretch(lam)
        if D is None:
            from .kinematics import NeedsCharge

            raise NeedsCharge("a uniaxial strip's lambda2 depends on its charge: give the state's D")
        # each state's lambda2 is a root search: a check of the same states against several limits asks for
        # it several times, so this film remembers the last few (by the states' values)
        lam, D = _a(lam), _a(D)
        key = _state_key(lam, D)
        kept = self._memo().get(key)
        if _same_states(kept, lam, D):
            return kept[2]
        return self.remember_transverse(lam, D, L.transverse_at(self.material, self.permittivity_F_per_m, lam, D), key)

    def remember_transverse(self, lam, D, l2, key=None, handed=False):
        """Keep lambda2 of states (lam, D) where it is free, found by a caller (a limit curve's root is the
        lambda2 of the states on it): the states' functions then need no root search (returns l2). handed: D and l2
        are the caller's own new arrays, handed over (kept as they are, made read-only), not copied."""
        lam, D = _a(lam), _a(D)
        # (copies: the caller may reuse its arrays)
        states = (D, _a(l2)) if handed else tuple(np.array(x, dtype=float) for x in (D, l2))
        kept = (np.array(lam, dtype=float),) + states
        for x in kept:
            x.flags.writeable = False
        return self._memo().put(_state_key(lam, D) if key is None else key, kept)[2]

    def charging_path(self, lam, D_start, D_end, points):
        """D [C/m^2] at ``points`` states along a charge (or discharge) at fixed stretches lam from D_start to
        D_end, (points, n): evenly spaced in D; where lambda2 is free, evenly spaced in lambda2 between the ends'
        widths instead, each D the one that holds its width (no root search), and the widths remembered for the
        states' functions. A design whose D would not rise (fall) monotonically so (a width that jumps on the
        way: the charge passes a peak of D(lambda2)) is sampled evenly in D, as is one whose charge does not change
        or whose ends are not states (nan)."""
        lam, D_start, D_end = np.broadcast_arrays(_a(lam), _a(D_start), _a(D_end))
        t = np.linspace(0.0, 1.0, points)[:, None]
        even = D_start + (D_end - D_start) * t
        if not self.loading.free or points < 3:
            return even
        x0, x1 = self._l2(lam, D_start), self._l2(lam, D_end)
        l2 = x0 + (x1 - x0) * t
        with np.errstate(invalid="ignore"):
            D = self.loading.charging_displacements(self.material, self.permittivity_F_per_m, lam, l2)
            D[0], D[-1], l2[0], l2[-1] = D_start, D_end, x0, x1  # (the ends exactly: their own widths)
            step = np.diff(D, axis=0) * np.sign(D_end - D_start)
            bad = ~np.all(step >= 0.0, axis=0)
        # a design whose charge does not change, or whose ends are not states (nan): evenly in D, as it is (W_2
        # at the uncharged width is 0 only to rounding: its D would be 1e-11, a charge where there is none)
        held = (D_start == D_end) | ~np.isfinite(D_start) | ~np.isfinite(D_end)
        D[:, held], l2[:, held] = even[:, held], np.where(np.isfinite(even[:, held]), x0[held], np.nan)
        bad &= ~held
        if bad.any():
            D[:, bad] = even[:, bad]
            l2[:, bad] = self.take(np.flatnonzero(bad))._l2(lam[bad], D[:, bad])
        self.remember_transverse(lam[None], D, l2)
        return D

    def _memo(self) -> Kept:
        memo = self.__dict__.get("_transverse_memo")  # (a batch's threads share it)
        return memo if memo is not None else self.__dict__.setdefault("_transverse_memo", Kept(_TRANSVERSE_MEMO))

    def one_film(self) -> "Membrane | None":
        """The batch's film as one design where every design has the same material, permittivity, thickness
        and breakdown law (what its limit curves read), else None; found once per film."""
        if "_one_film" not in self.__dict__:
            one = self.take(0)  # (the material or breakdown law may be a batch where the film's sizes are not)

            def same(v, v0):
                v, v0 = np.asarray(v), np.asarray(v0)
                return v.shape == np.broadcast_shapes(v.shape, v0.shape) and bool(np.all(v == v0))

            pairs = [(self.permittivity_F_per_m, one.permittivity_F_per_m), (self.L3_m, one.L3_m),
                     (self.breakdown.coefficients_V_per_m, one.breakdown.coefficients_V_per_m)]
            uniform = self.material.one_design() is not None and all(same(v, v0) for v, v0 in pairs)
            self.__dict__["_one_film"] = one if uniform else None
        return self.__dict__["_one_film"]

    def _areal(self, lam, D):
        return self.loading.areal_stretch(lam) if not self.loading.free else _a(lam) * self._l2(lam, D)

    def transverse_stretch(self, lam, D=None):
        """lambda2 [-] (a free mode: of the state (lam, D); the caller's own array, not the remembered one)."""
        l2 = self._l2(lam, D)
        return np.array(l2) if self.loading.free else l2

    def thickness_stretch(self, lam, D=None):
        """lambda3 = 1 / (lambda1 lambda2) [-]."""
        return 1.0 / self._areal(lam, D)

    def areal_stretch(self, lam, D=None):
        """a = lambda1 lambda2 [-]."""
        return self._areal(lam, D)

    def strain_energy(self, lam, D=None):
        """W along the loading mode [J/m^3] (a free mode: W(lam, lambda2 of the state))."""
        if self.loading.free:
            return self.material.planar(lam, self._l2(lam, D), 0, True)[0]
        return self.loading.energy(self.material, lam)

    def free_energy_density(self, lam, D):
        """F(lam, D) [J/m^3]."""
        if self.loading.free:
            lam = _a(lam)
            l2 = self._l2(lam, D)
            a = lam * l2
            return self.material.planar(lam, l2, 0, True)[0] + _a(D) ** 2 / (2.0 * self.permittivity_F_per_m * a * a)
        a = self.loading.areal_stretch(lam)
        return self.strain_energy(lam) + _a(D) ** 2 / (2.0 * self.permittivity_F_per_m * a * a)

    def nominal_stress(self, lam, D):
        """s1(lam, D) [Pa]: along the driven direction."""
        lam = _a(lam)
        if self.loading.free:
            l2 = self._l2(lam, D)
            a = lam * l2
            return self.material.planar(lam, l2, 1, False)[1] - _a(D) ** 2 / (self.permittivity_F_per_m * a * a * lam)
        a = self.loading.areal_stretch(lam)
        return self.loading.stress(self.material, lam) - _a(D) ** 2 / (self.permittivity_F_per_m * a * a * lam)

    def transverse_stress(self, lam, D):
        """s2(lam, D) [Pa]: along the transverse direction (0 in a free mode, to its solver's tolerance)."""
        lam = _a(lam)
        l2 = self._l2(lam, D)
        a = lam * l2
        w2 = (self.material.planar(lam, l2, 1, False)[2] if self.loading.free
              else self.loading.transverse_stress(self.material, lam))
        return w2 - _a(D) ** 2 / (self.permittivity_F_per_m * a * a * l2)

    def work_stress(self, lam, D):
        """dF/dlambda1 along the mode at fixed D [Pa]: the mechanical work per volume is its integral
        over lambda1 (2 s equal-biaxially, s1 in pure shear and uniaxially, where s2 = 0)."""
        lam = _a(lam)
        if self.loading.free:
            return self.nominal_stress(lam, D)
        a, da, _ = self.loading.areal(lam)
        return self.loading.work_stress(self.material, lam) - _a(D) ** 2 * da / (self.permittivity_F_per_m * a**3)

    def nominal_field(self, lam, D):
        """E_nom(lam, D) = D / (eps a^2) [V/m]."""
        a = self._areal(lam, D)
        return _a(D) / (self.permittivity_F_per_m * a * a)

    def true_field(self, lam, D):
        """E(lam, D) = D / (eps a) [V/m]: the field that breaks the film down."""
        return _a(D) / (self.permittivity_F_per_m * self._areal(lam, D))

    def breakdown_stretch(self, lam, D=None):
        """sqrt(lambda1 lambda2), where the breakdown field is evaluated [-]."""
        if self.loading.free:
            return np.sqrt(self._areal(lam, D))
        return self.loading.breakdown_stretch(lam)

    def breakdown_field(self, lam, D=None):
        """E_B at the breakdown stretch sqrt(lambda1 lambda2) [V/m]."""
        return self.breakdown.field(self.breakdown_stretch(lam, D))

    def breakdown_field_derivative(self, lam):
        """d E_B / d lambda1 along the mode [V/m] (a prescribed mode)."""
        lam = _a(lam)
        a, da, _ = self.loading.areal(lam)
        u = self.loading.breakdown_stretch(lam)
        return self.breakdown.derivative(u) * da / (2.0 * u)

    def capacitance(self, lam, D=None):
        """C(lam) = eps a^2 A0 / L3 [F] (a free mode: of the state (lam, D))."""
        a = self._areal(lam, D)
        return self.permittivity_F_per_m * a * a * self.area_m2 / self.L3_m

    def voltage(self, lam, D):
        """phi = E_nom L3 [V]."""
        return self.nominal_field(lam, D) * self.L3_m

    def charge(self, D):
        """Q = D A0 [C]."""
        return _a(D) * self.area_m2

    def displacement_at_voltage(self, lam, voltage_V):
        """D such that the film at stretch lam holds voltage phi: D = eps a^2 phi / L3 [C/m^2] (a free mode:
        the first such D as the charge rises, below the runaway: ``Uniaxial.voltage_transverse``; nan above
        the most the strip holds there)."""
        if self.loading.free:
            lam, phi = np.broadcast_arrays(_a(lam), _a(voltage_V) + 0.0 * self.L3_m)
            k = phi * phi * self.permittivity_F_per_m * lam * lam / self.L3_m**2
            l2 = self.loading.voltage_transverse(self.material, lam, k)
            return self._displacement_on_s2_zero(lam, l2, phi)
        a = self.loading.areal_stretch(lam)
        return self.permittivity_F_per_m * a * a * voltage_V / self.L3_m

    def displacement_at_true_field(self, lam, field_V_per_m):
        """D such that the true field is E: D = eps a E [C/m^2] (a free mode: the first root in lambda2 of
        eps E^2 = l2 W_2)."""
        if self.loading.free:
            lam, E = np.broadcast_arrays(_a(lam), _a(field_V_per_m))
            k = self.permittivity_F_per_m * E * E
            l2 = self.loading.first_root(self.material, lam, lambda x1, x2, w, c: c - x2 * w[2], order=1, args=(k,),
                                         pointwise=True)
            return self._displacement_on_s2_zero(lam, l2, E)
        return self.permittivity_F_per_m * self.loading.areal_stretch(lam) * field_V_per_m

    def _displacement_on_s2_zero(self, lam, l2, sign):
        """D = sqrt(eps l1^2 l2^3 W_2) on s2 = 0 [C/m^2], with the sign of ``sign``; nan where no finite root
        (the voltage is past the strip's pull-in at this stretch)."""
        w2 = self.material.planar(lam, np.where(np.isfinite(l2), l2, 1.0), 1, False)[2]
        D = np.sqrt(np.maximum(self.permittivity_F_per_m * lam * lam * l2**3 * w2, 0.0))
        return np.where(np.isfinite(l2), np.sign(sign) * D, np.nan)

    def charging_work(self, lam, D_from, D_to):
        """Work per reference volume done ON the film charging it at fixed stretch from D_from to D_to
        [J/m^3]: the change of F (a prescribed mode: of the Maxwell term alone, W does not move)."""
        if self.loading.free:
            return self.free_energy_density(lam, D_to) - self.free_energy_density(lam, D_from)
        a = self.loading.areal_stretch(lam)
        return (_a(D_to) ** 2 - _a(D_from) ** 2) / (2.0 * self.permittivity_F_per_m * a * a)

    def __post_init__(self):
        for f in ("permittivity_F_per_m", "L1_m", "L2_m", "L3_m", "density_kg_per_m3", "rupture_stretch"):
            object.__setattr__(self, f, _a(getattr(self, f)))

    def take(self, idx) -> "Membrane":
        """The subset ``idx`` of a batch of membranes."""

        def pick(x):
            x = np.asarray(x)
            return x[idx] if x.ndim else x

        sub = Membrane(
            self.material.take(idx), pick(self.permittivity_F_per_m), self.breakdown.take(idx),
            pick(self.L1_m), pick(self.L2_m), pick(self.L3_m), pick(self.density_kg_per_m3),
            pick(self.rupture_stretch),
            None if self.branches is None else self.branches.take(idx),
            None if self.leakage is None else self.leakage.take(idx),
            self.loading.take(idx), self.port.take(idx),
        )
        one = self.__dict__.get("_one_film")
        if one is not None and holds_designs(sub.permittivity_F_per_m, sub.L1_m, sub.L2_m, sub.L3_m) and \
                0 not in sub.material.batch_shape:  # (a subset of one film is that film)
            sub.__dict__["_one_film"] = one
        return sub

    @property
    def batch_size(self) -> int:
        """The number of designs its arrays hold (the longest; its loading mode's design values too)."""
        sizes = [np.size(getattr(self, f)) for f in ("permittivity_F_per_m", "L1_m", "L2_m", "L3_m",
                                                      "density_kg_per_m3", "rupture_stretch")]
        return max(sizes + [np.size(v) for v in self.loading.parameters().values()])

    @property
    def dissipative(self):
        """Per design (or scalar), whether the film loses energy: a branch with a spring, or leakage."""
        out = np.zeros(np.shape(self.L3_m), bool)
        if self.branches is not None:
            out = out | self.branches.active
        if self.leakage is not None:
            out = out | self.leakage.active
        return out

    def elastic(self) -> "Membrane":
        """The same film without its dissipation (its infinitely slow limit: W_eq alone)."""
        from dataclasses import replace

        return replace(self, branches=None, leakage=None)
