"""The mechanical port of a generator (MODEL.md section 10): how its driver does work on the film.

A sheet is pulled along its edges (force and stretch); a balloon and an inflated diaphragm are driven by
a pressure ``p`` on an enclosed or displaced volume ``V``. In the balloon and in the uniform spherical cap of
a diaphragm every material point is stretched equal-biaxially by one ``lam``, so the state stays
``(lam, D)`` and every energy is the flat film's of the same reference volume ``V0``: the port changes what
the driver sees, not the film. From ``p dV = V0 2 s dlam`` (equal-biaxially ``dF/dlam = 2 s``):

    p(lam, D) = 2 V0 s(lam, D) / V'(lam)

Under pressure control the state is stable while ``V0 F - p V`` (minus ``phi Q`` at a held voltage) has
a positive second derivative in lam; with ``kappa = V'' / V'`` the voltage-held boundary is
``D^2 < eps a^4 (W'' - kappa W') / (a'^2 + a a'' - kappa a a')`` (``limits.emi_boundary_sq``; a sheet under
a dead load has ``kappa = 0``), and at fixed charge the condition is that ``p`` rises with ``lam``.

Each port holds its design values (scalars, or arrays over a batch of designs).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import ClassVar

import numpy as np

from .arrays import first_true


def _a(x):
    return np.asarray(x, dtype=float)


@dataclass(frozen=True)
class Port:
    """A flat sheet stretched at its edges: no pressure-volume port (``kappa = 0``: a dead load does no
    work on the film's curvature)."""

    name: ClassVar[str] = "sheet"
    #: the driver's variables are a pressure and a volume
    pressure_driven: ClassVar[bool] = False

    @classmethod
    def build(cls, radius_m=None, thickness_m=None, prestretch=None) -> "Port":
        """The port of a geometry's design values (a sheet has none of them)."""
        return SHEET

    def take(self, idx) -> "Port":
        return self

    def volume_curvature(self, lam):
        """kappa = V''(lam) / V'(lam) [1/-]: 0 for a sheet."""
        return np.zeros_like(_a(lam))

    def flat_stretch(self):
        """The least stretch of the geometry (the diaphragm flat at its prestretch) [-]."""
        return 1.0


@dataclass(frozen=True)
class _Inflated(Port):
    """A film of thickness H [m] inflated by a pressure, sized by a radius [m] (a balloon's, a diaphragm's
    frame): what the two share. A subclass gives its reference area and its volume V(lam)."""

    radius_m: np.ndarray = 1.0
    thickness_m: np.ndarray = 1.0

    pressure_driven: ClassVar[bool] = True

    def take(self, idx) -> "_Inflated":
        return type(self)(*(_take(getattr(self, f.name), idx) for f in fields(self)))

    @property
    def reference_volume_m3(self):
        """V0 = A0 H [m^3]."""
        return self.reference_area_m2 * _a(self.thickness_m)


@dataclass(frozen=True)
class Balloon(_Inflated):
    """A spherical balloon of reference radius R [m] and thickness H: lam = r / R, V = 4/3 pi R^3 lam^3,
    V0 = 4 pi R^2 H, so p = 2 H s / (R lam^2)."""

    name: ClassVar[str] = "balloon"

    @classmethod
    def build(cls, radius_m=None, thickness_m=None, prestretch=None) -> "Balloon":
        return cls(radius_m, thickness_m)

    @property
    def reference_area_m2(self):
        return 4.0 * np.pi * _a(self.radius_m) ** 2

    def volume(self, lam):
        """The enclosed volume V [m^3]."""
        return 4.0 / 3.0 * np.pi * _a(self.radius_m) ** 3 * _a(lam) ** 3

    def volume_derivative(self, lam):
        """dV/dlam [m^3]."""
        return 4.0 * np.pi * _a(self.radius_m) ** 3 * _a(lam) ** 2

    def volume_curvature(self, lam):
        return 2.0 / _a(lam)


@dataclass(frozen=True)
class Diaphragm(_Inflated):
    """A circular film of thickness H prestretched equal-biaxially by lam_p to a frame of radius a [m] and
    inflated to a uniform spherical cap of height z = zeta a: lam = lam_p sqrt(1 + zeta^2), the displaced
    volume V = pi a^3 zeta (3 + zeta^2) / 6, V0 = pi a^2 H / lam_p^2, so p = 4 H zeta s / (a lam (1 + zeta^2));
    flat (zeta = 0, p = 0) at lam = lam_p."""

    prestretch: np.ndarray = 1.0

    name: ClassVar[str] = "diaphragm"

    @classmethod
    def build(cls, radius_m=None, thickness_m=None, prestretch=None) -> "Diaphragm":
        return cls(radius_m, thickness_m, 1.0 if prestretch is None else prestretch)

    @property
    def reference_area_m2(self):
        return np.pi * _a(self.radius_m) ** 2 / _a(self.prestretch) ** 2

    def flat_stretch(self):
        return self.prestretch

    def cap_height_ratio(self, lam):
        """zeta = z / a = sqrt((lam / lam_p)^2 - 1) [-] (0 at and below the flat stretch)."""
        q = (_a(lam) / _a(self.prestretch)) ** 2 - 1.0
        return np.sqrt(np.maximum(q, 0.0))

    def cap_height(self, lam):
        """The cap's height z [m]."""
        return self.cap_height_ratio(lam) * _a(self.radius_m)

    def volume(self, lam):
        z = self.cap_height_ratio(lam)
        return np.pi * _a(self.radius_m) ** 3 * z * (3.0 + z * z) / 6.0

    def volume_derivative(self, lam):
        """dV/dlam = pi a^3 lam^3 / (2 lam_p^4 zeta) [m^3] (inf at the flat stretch)."""
        z = self.cap_height_ratio(lam)
        with np.errstate(divide="ignore"):
            return np.pi * _a(self.radius_m) ** 3 * _a(lam) ** 3 / (2.0 * _a(self.prestretch) ** 4 * z)

    def volume_curvature(self, lam):
        """kappa = 3 / lam - lam / (lam_p^2 zeta^2) (-inf at the flat stretch)."""
        lam = _a(lam)
        z = self.cap_height_ratio(lam)
        with np.errstate(divide="ignore"):
            return 3.0 / lam - lam / (_a(self.prestretch) ** 2 * z * z)


def _take(v, idx):
    v = np.asarray(v)
    return v[idx] if v.ndim else v


SHEET = Port()

#: The geometries by name (``[geometry] kind``).
PORTS: dict[str, type[Port]] = {"sheet": Port, "balloon": Balloon, "diaphragm": Diaphragm}


def port_for(kind: str, radius_m=None, thickness_m=None, prestretch=None) -> Port:
    """The port of a geometry (``[geometry] kind``) with its design values (scalars or arrays)."""
    return PORTS[kind].build(radius_m, thickness_m, prestretch)


def pressure(port: Port, lam, s_Pa):
    """The pressure [Pa] in equilibrium with the nominal stress s at stretch lam: 2 V0 s / V'(lam)."""
    V0 = port.reference_volume_m3
    with np.errstate(divide="ignore", invalid="ignore"):
        p = 2.0 * V0 * _a(s_Pa) / port.volume_derivative(lam)
    return np.where(np.isfinite(p), p, 0.0)  # flat diaphragm: no pressure holds it


def uncharged_pressure(port: Port, membrane, lam):
    """The pressure [Pa] that holds the uncharged film at stretch lam."""
    return pressure(port, lam, membrane.loading.stress(membrane.material, lam))


@dataclass(frozen=True)
class SnapThrough:
    """The uncharged film's pressure-stretch curve under pressure control (one design): its limit point
    (``stretch``, ``pressure_Pa``: the pressure peaks and the film snaps through), and for a stiffening
    model the minimum after it (``lower_stretch``, ``lower_pressure_Pa``); nan where the curve has none
    in the range searched."""

    stretch: float
    pressure_Pa: float
    lower_stretch: float = np.nan
    lower_pressure_Pa: float = np.nan


def snap_through(port: Port, membrane, lam_max: float | None = None, scan_points: int = 2000) -> SnapThrough:
    """The stationary points of the uncharged p(lam) (one design), bracketed by a scan and refined to
    rounding: dp/dlam = 0 where W'' = kappa W' (the zero-charge stability boundary)."""
    from .roots import peak_and_fold

    m = membrane
    L = m.loading
    top = float(np.ravel(L.max_stretch(m.material))[0])
    lo = float(np.ravel(port.flat_stretch())[0]) * (1.0 + 1e-9)
    hi = min(lam_max or 20.0 * lo, 0.999 * top if np.isfinite(top) else np.inf)

    def rise(x, idx=None):  # the sign of dp/dlam: W'' - kappa W' (V' > 0)
        x = np.asarray(x, float)
        return L.work_stiffness(m.material, x) - port.volume_curvature(x) * L.work_stress(m.material, x)

    return SnapThrough(*peak_and_fold(rise, np.geomspace(lo, hi, scan_points),
                                      lambda x: uncharged_pressure(port, m, x)))


def fixed_charge_stiffness(membrane, lam):
    """(A, B) [Pa, Pa m^4/C^2] of a pressure-held state's stiffness with its charge held, F_ll - kappa F_l =
    A - B D^2 (the second derivative of V0 F(lam, D) - p V(lam) in lam, over V0; kappa = V'' / V'): from
    F = W + D^2 / (2 eps a^2), F_l = W' - D^2 a' / (eps a^3) and F_ll = W'' - D^2 (a'' a - 3 a'^2) / (eps a^4)."""
    lam = _a(lam)
    m, L = membrane, membrane.loading
    a, da, dda = L.areal(lam)
    eps = m.permittivity_F_per_m
    kappa = membrane.port.volume_curvature(lam)
    w1 = L.work_stress(m.material, lam)
    finite = np.isfinite(kappa)
    k = np.where(finite, kappa, 0.0)
    A = L.work_stiffness(m.material, lam) - k * w1
    B = (dda * a - 3.0 * da * da) / (eps * a**4) - k * da / (eps * a**3)
    # a flat diaphragm (kappa -> -inf): both over -kappa, W' - D^2 a' / (eps a^3) (its tension, as for D_EMI)
    return np.where(finite, A, w1), np.where(finite, B, da / (eps * a**3))


def stable_at_fixed_charge(membrane, lam, D):
    """Whether a pressure-held state (lam, D) is stable with its charge held (an open circuit): the second
    derivative of V0 F(lam, D) - p V(lam) in lam is positive (:func:`fixed_charge_stiffness`); the same as p
    rising with the volume at fixed charge."""
    A, B = fixed_charge_stiffness(membrane, lam)
    D = _a(D)
    return A - B * D * D > 0


def stretch_at_pressure(port: Port, membrane, pressure_Pa, scan_points: int = 400):
    """The stretch [-] where the uncharged film's pressure equals ``pressure_Pa`` on its stable branch (from
    flat up to the snap-through), per design of a batch, and the snap-through pressure [Pa] of each (the
    largest pressure that branch holds): (stretch, snap pressure), the stretch nan where the pressure is
    beyond the snap-through or below 0. A scan brackets both, ``core.roots`` refines them."""
    from .roots import find_root

    m, L = membrane, membrane.loading
    P = np.atleast_1d(_a(pressure_Pa))
    fields = [np.size(v) for v in vars(port).values()]
    n = max([P.size, m.batch_size] + fields)
    P = np.broadcast_to(P, (n,))
    flat = np.broadcast_to(_a(port.flat_stretch()), (n,)) * (1.0 + 1e-9)
    top = np.broadcast_to(_a(L.max_stretch(m.material)), (n,))
    hi = np.minimum(20.0 * flat, np.where(np.isfinite(top), 0.999 * top, np.inf))
    frac = np.linspace(0.0, 1.0, scan_points)[:, None]
    lam = flat * (hi / flat) ** frac  # (scan, n), geometric from flat

    whole_m, whole_port = m.batch_size > 1, max(fields, default=1) > 1

    def p_of(x, idx=None):  # the designs idx (a batch of one design broadcasts over the pressures)
        sub = m.take(idx) if idx is not None and whole_m else m
        prt = port.take(idx) if idx is not None and whole_port else port
        return uncharged_pressure(prt, sub, x)

    p = p_of(lam)
    falling = np.diff(p, axis=0) <= 0
    k = np.where(falling.any(axis=0), first_true(falling), scan_points - 1)  # the scan's last rise
    snap = p[k, np.arange(n)]
    # refine the peak where the scan has one: the root of dp/dlam, by a central difference of p
    peaked = np.flatnonzero(falling.any(axis=0) & (k > 0))
    if peaked.size:
        def dp(x, j):
            h = 1e-7 * x
            return p_of(x + h, peaked[j]) - p_of(x - h, peaked[j])

        lo_x, hi_x = lam[k[peaked] - 1, peaked], lam[np.minimum(k[peaked] + 1, scan_points - 1), peaked]
        x = find_root(dp, lo_x, hi_x, xtol=0.0)
        snap, peak_at = snap.copy(), lam[k, np.arange(n)].copy()
        refined = p_of(x, peaked)
        higher = refined > snap[peaked]
        snap[peaked] = np.where(higher, refined, snap[peaked])
        peak_at[peaked] = np.where(higher, x, peak_at[peaked])
    else:
        peak_at = lam[k, np.arange(n)]
    out = np.full(n, np.nan)
    ok = np.flatnonzero((P >= 0) & (P < snap))
    if ok.size:
        below = p[:, ok] < P[ok]  # the branch rises from 0 (flat) or from the uncharged balloon's 0
        upto = np.arange(scan_points)[:, None] <= k[ok][None, :]
        reached = ~below & upto
        j = np.maximum(first_true(reached), 1)  # the first scan node at or above P
        lo_x, hi_x = lam[j - 1, ok], lam[j, ok]
        # P above every scan node but below the refined peak: between the scan's last rise and the peak
        past = ~reached.any(axis=0)
        lo_x = np.where(past, lam[k[ok], ok], lo_x)
        hi_x = np.where(past, peak_at[ok], hi_x)
        P_ok = P[ok]

        def f(x, jj):
            return p_of(x, ok[jj]) - P_ok[jj]

        out[ok] = find_root(f, lo_x, hi_x, xtol=0.0)
        out[ok] = np.where(P_ok == 0, flat[ok] / (1.0 + 1e-9), out[ok])
    return out, snap
