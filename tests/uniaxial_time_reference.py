"""Independent reference: the constant-charge cycle of a dielectric-elastomer generator run in time,
for a planar film with viscoelastic branches and leakage, in pure shear (lambda2 = c clamped) and in
uniaxial loading (lambda2 free: s2 = 0 at every instant, branches and charge included).

numpy + scipy only; does NOT import the project (``degcli``).  The physics is MODEL.md sections 2, 3,
7 and 9 (the contract); the project's code was read only for conventions (units, ramps, what is reported).

Notation (per unit REFERENCE volume unless said otherwise)
----------------------------------------------------------
lambda1 = l1 (driven), lambda2 = l2 (transverse, in plane), lambda3 = 1/(l1 l2) (incompressible).
D = Q / (L1 L2) (nominal displacement), V0 = L1 L2 L3, A0 = L1 L2.
Branch i (i = 1..N): shear modulus G_i, relaxation time tau_i, viscous stretches xi_i1, xi_i2,
xi_i3 = 1/(xi_i1 xi_i2); elastic stretches x_ik = lambda_k / xi_ik.  The state carries e_ik = ln xi_ik.

Free energy (MODEL.md 2, 9):
    F(l1, l2, D, xi) = W(l1, l2) + sum_i G_i/2 (x_i1^2 + x_i2^2 + x_i3^2 - 3) + D^2 / (2 eps l1^2 l2^2)
    W(l1, l2) = sum_k mu_k/alpha_k (l1^a_k + l2^a_k + l3^a_k - 3)      (one-term Ogden, seed convention)
Stresses (partial derivatives at fixed D and xi):
    s1 = W_1 + sum_i G_i (x_i1^2 - x_i3^2)/l1 - D^2/(eps l1^3 l2^2),   W_1 = sum mu (l1^a - l3^a)/l1
    s2 = W_2 + sum_i G_i (x_i2^2 - x_i3^2)/l2 - D^2/(eps l1^2 l2^3),   W_2 = sum mu (l2^a - l3^a)/l2
Nominal field / voltage / true field:
    E_nom = dF/dD = D/(eps l1^2 l2^2) = phi/L3,   phi = L3 D/(eps l1^2 l2^2),   E = D/(eps l1 l2)
Isotropic flow (MODEL.md 9), k = 1, 2:
    d e_ik/dt = (2 x_ik^2 - x_ij^2 - x_il^2) / (6 tau_i)     ({j, l} the other two directions)
Viscous dissipation rate (per reference volume):
    G_i/(2 tau_i) sum_{k=1..3} (x_ik^2 - m_i)^2,  m_i = mean_k x_ik^2   (= -dF/de . de/dt, >= 0)
Leakage (MODEL.md 7, 9): true current density j = sigma(E) E, sigma = sigma0 exp(|E|/Ec), through the
current area l1 l2 A0, so on open circuit dD/dt = -sigma(E) E l1 l2 = -sigma(E) D / eps, and the
leakage dissipation rate per reference volume is I phi / V0 = sigma(E) E^2 (l1 l2 l3 = 1).

How lambda2 is found
--------------------
pure shear: l2 = c (the design's transverse stretch), always.
uniaxial: l2 solves s2(l2; l1, D, xi) = 0.  At fixed (l1, D, xi), ds2/dl2 = W_22 + sum_i G_i (1/xi_i2^2
+ 3 x_i3^2/l2^2) + 3 D^2/(eps l1^2 l2^4) > 0 (W_22 > 0 for Ogden with alpha > 1), and s2 -> -inf as
l2 -> 0, s2 -> +inf as l2 -> inf: the root is unique, hence the physical one (at D = 0 with relaxed
branches it is l1^-1/2).  It is found by scipy.optimize.brentq on a bracket grown geometrically around
a guess (the last root, or l1^-1/2) until s2 changes sign, to machine precision.

The cycle (constant charge; period T = 1/f, t_s = stretch_fraction T)
---------------------------------------------------------------------
a -> b STRETCH (0 <= t <= t_s): l1 ramps lambda_min -> lambda_m, D = 0, open circuit.  Ramp: linear
       l1 = l_from + (l_to - l_from) u, u = (t - t0)/duration; "cosine": l_from + span (1 - cos(pi u))/2.
b -> c PRIME (instantaneous at l1 = lambda_m, xi frozen): D such that phi = phi_in.  Pure shear: closed
       form D_c = eps l1^2 c^2 phi_in / L3.  Uniaxial: phi(D) = L3 D/(eps l1^2 l2(D)^2) with l2(D) the
       s2 = 0 root; l2 grows with D, so phi(D) < phi_in for D < D0 = eps l1^2 l2(0)^2 phi_in/L3; the
       physical (first, continuously reached) root is bracketed by marching up from D0 in 0.5 % steps
       and refined by brentq; dphi/dD > 0 is checked there (no pull-in).
c -> d RELAX_OPEN (t_s <= t <= T): l1 ramps back to lambda_min, charge on open circuit, moved by leakage.
d -> a DISCHARGE (instantaneous at l1 = lambda_min, xi frozen): D -> 0 (l2 jumps back in uniaxial).

Energies per leg [J] (work done ON the film)
-------------------------------------------
mechanical: V0 int s1 dl1 = V0 int s1 l1_dot dt (integrated as an extra ODE component).  The transverse
    work V0 int s2 dl2 vanishes: dl2 = 0 in pure shear, s2 = 0 in uniaxial.  Zero on PRIME/DISCHARGE
    (l1 fixed there; the transverse term is zero for the same reasons).
electrical: int phi dQ_circuit.  Zero on the open-circuit legs (no circuit current; the leak current is
    internal and is dissipation).  On PRIME/DISCHARGE, with xi frozen and l1 fixed, dF = s2 dl2 + E_nom dD
    = E_nom dD (s2 = 0 or dl2 = 0), hence the electrical work is exactly V0 (F(end) - F(start)), branches
    and the transverse relaxation included (in uniaxial this is NOT Q^2/2C: C changes as it charges).  It
    is also computed independently as V0 int E_nom(D, l2(D)) dD along the quasi-static charging path
    (scipy.integrate.quad) and the two are compared (``prime_quad_J``).
viscous and leakage dissipation: time integrals of the rates above (extra ODE components).
Closure per leg: mech + elec = V0 (F(end) - F(start)) + viscous + leakage; around the steady cycle (the
state at a repeats) mech_net + elec_net = viscous + leakage.  Harvested = -(elec_net).

Periodic steady state
---------------------
The cycle map P: e(a) -> e(a after one cycle) (2N unknowns).  In pure shear P does not depend on the
charge; in uniaxial it does (l2 depends on D and xi), so P is the whole cycle, priming included.  P(e) = e
is solved by Newton's method with a forward-difference Jacobian (step 1e-6 in ln xi; chord updates,
refreshed when the contraction stalls), from a start given by linear Maxwell elements (see
``_linear_guess``), to |P(e) - e|_inf < 1e-12 (falls back to plain repetition).

Integration: scipy.integrate.solve_ivp, LSODA by default (Radau and DOP853 selectable: they agree with it
to ~1e-11 in the harvest, ~5e-10 in the viscous energy of a 20 s period; Radau is ~15x slower here because
every right-hand side solves for lambda2), rtol 1e-11, atol = 1e-3 rtol x scale per component (ln xi: 1,
D: D_c, energies per volume: the stress scale sum mu alpha/2 + sum G).  The energies are extra components of
the same ODE (their quadrature is the integrator's).
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

# ---------------------------------------------------------------------------------------------
# units and configuration (own tiny parser: number + unit with an SI prefix)
# ---------------------------------------------------------------------------------------------

_PREFIX = {"": 1.0, "k": 1e3, "M": 1e6, "G": 1e9, "m": 1e-3, "u": 1e-6, "µ": 1e-6, "n": 1e-9, "p": 1e-12,
           "c": 1e-2}
#: the repository (the presets are read from its data as TOML, not through the project)
ROOT = Path(__file__).resolve().parents[1]

_BASE = {"Pa", "V", "F/m", "V/m", "m", "s", "Hz", "S/m"}


def si(value) -> float:
    """A config value in SI: a plain number as is, a string "<number> <prefix><unit>" converted."""
    if isinstance(value, (int, float)):
        return float(value)
    m = re.fullmatch(r"\s*([-+0-9.eE]+)\s*(\S*)\s*", str(value))
    if not m:
        raise ValueError(f"cannot parse {value!r}")
    num, unit = float(m.group(1)), m.group(2)
    if unit == "":
        return num
    for base in sorted(_BASE, key=len, reverse=True):
        if unit.endswith(base):
            pre = unit[: -len(base)]
            if pre in _PREFIX:
                return num * _PREFIX[pre]
    raise ValueError(f"unknown unit in {value!r}")


@dataclass(frozen=True)
class Material:
    mu: tuple                 # Ogden mu_k [Pa] (seed convention mu_k/alpha_k)
    alpha: tuple              # Ogden alpha_k
    eps: float                # permittivity [F/m]
    G: tuple = ()             # branch shear moduli [Pa]
    tau: tuple = ()           # branch relaxation times [s]
    sigma0: float = 0.0       # leakage conductivity at zero field [S/m] (0: no leakage)
    Ec: float = np.inf        # leakage field scale [V/m]


@dataclass(frozen=True)
class Design:
    L1: float
    L2: float
    L3: float
    lam_min: float
    lam_m: float
    phi_in: float             # [V]
    frequency: float          # [Hz]
    stretch_fraction: float = 0.5
    cosine: bool = False
    mode: str = "pure_shear"  # "pure_shear" | "uniaxial"
    c: float = 1.0            # clamped transverse stretch (pure shear)

    @property
    def V0(self):
        return self.L1 * self.L2 * self.L3


def load(path: str | Path, **overrides) -> tuple[Material, Design]:
    """Material and design from a deg TOML (material preset resolved from degcli/data/materials, read as
    data).  overrides: fields of Design (lam_m, phi_in, frequency, mode, c, ...) or of Material."""
    path = Path(path)
    cfg = tomllib.loads(path.read_text())
    mat = cfg["material"]
    if "preset" in mat:
        pre = ROOT / "degcli" / "data" / "materials" / f"{mat['preset']}.toml"
        base = tomllib.loads(pre.read_text())["material"]
        base.update({k: v for k, v in mat.items() if k != "preset"})
        mat = base
    if mat.get("model", "ogden") != "ogden":
        raise NotImplementedError("only the Ogden model is implemented here")
    if "permittivity" in mat:
        eps = si(mat["permittivity"])
    else:
        eps = float(mat["relative_permittivity"]) * 8.8541878128e-12
    ve = mat.get("viscoelastic", {})
    lk = mat.get("leakage", {})
    material = Material(tuple(si(x) for x in mat["mu"]), tuple(float(a) for a in mat["alpha"]), eps,
                        tuple(si(x) for x in ve.get("shear_moduli", [])),
                        tuple(si(x) for x in ve.get("relaxation_times", [])),
                        si(lk["sigma_0"]) if "sigma_0" in lk else 0.0,
                        si(lk["field_scale"]) if "field_scale" in lk else np.inf)
    g, cy = cfg["geometry"], cfg["cycle"]
    tm = cy.get("timing", {})
    if "frequency" in tm:
        f = si(tm["frequency"])
    elif "period" in tm:
        f = 1.0 / si(tm["period"])
    else:
        f = 1.0
    design = Design(si(g["L1"]), si(g["L2"]), si(g["L3"]), float(cy.get("lambda_min", 1.0)),
                    float(cy["lambda_m"]), si(cy["phi_in"]), f, float(tm.get("stretch_fraction", 0.5)),
                    tm.get("profile", "linear") == "cosine", cy.get("loading", "pure_shear"),
                    float(cy.get("transverse_stretch", 1.0)))
    mfields = {k: v for k, v in overrides.items() if k in Material.__dataclass_fields__}
    dfields = {k: v for k, v in overrides.items() if k in Design.__dataclass_fields__}
    return replace(material, **mfields), replace(design, **dfields)


# ---------------------------------------------------------------------------------------------
# the reference
# ---------------------------------------------------------------------------------------------

@dataclass
class LegResult:
    name: str
    mechanical_J: float
    electrical_J: float
    viscous_J: float
    leakage_J: float
    F_start_J: float          # V0 F at the start
    F_end_J: float
    state_start: dict = field(default_factory=dict)
    state_end: dict = field(default_factory=dict)
    sol: object = None        # solve_ivp solution (dense) for the legs in time
    extra: dict = field(default_factory=dict)

    @property
    def residual_J(self):
        """mech + elec - V0 dF - dissipated (zero up to the integration error)."""
        return (self.mechanical_J + self.electrical_J - (self.F_end_J - self.F_start_J)
                - self.viscous_J - self.leakage_J)


class Reference:
    def __init__(self, material: Material, design: Design, rtol=1e-11, method="LSODA", atol_factor=1e-3):
        self.m, self.d = material, design
        self.mu = np.asarray(material.mu, float)
        self.alpha = np.asarray(material.alpha, float)
        self.eps = material.eps
        self.G = np.asarray(material.G, float)
        self.tau = np.asarray(material.tau, float)
        self.N = self.G.size
        self.rtol, self.method, self.atol_factor = rtol, method, atol_factor
        if design.mode not in ("pure_shear", "uniaxial"):
            raise ValueError(design.mode)
        self.free = design.mode == "uniaxial"
        self.T = 1.0 / design.frequency
        self.ts = design.stretch_fraction * self.T
        self.nfev = 0
        self._l2_guess = None
        self.stress_scale = float(np.sum(np.abs(self.mu * self.alpha)) / 2 + np.sum(self.G))

    # --- kinematics of the driver -------------------------------------------------------------
    def ramp(self, t, leg):
        """(l1, l1_dot) at time t on leg 'up' (a -> b) or 'down' (c -> d)."""
        d = self.d
        if leg == "up":
            t0, dur, lf, lt = 0.0, self.ts, d.lam_min, d.lam_m
        else:
            t0, dur, lf, lt = self.ts, self.T - self.ts, d.lam_m, d.lam_min
        u = min(max((t - t0) / dur, 0.0), 1.0)
        span = lt - lf
        if d.cosine:
            return lf + span * 0.5 * (1 - math.cos(math.pi * u)), span * 0.5 * math.pi * math.sin(math.pi * u) / dur
        return lf + span * u, span / dur

    # --- constitutive functions (scalars; e1, e2: arrays (N,) of ln xi) -------------------------
    def W(self, l1, l2):
        l3 = 1.0 / (l1 * l2)
        a = self.alpha
        return float(np.sum(self.mu / a * (l1**a + l2**a + l3**a - 3.0)))

    def W_k(self, l1, l2):
        """(W_1, W_2, W_22)."""
        l3 = 1.0 / (l1 * l2)
        a, mu = self.alpha, self.mu
        p1, p2, p3 = l1**a, l2**a, l3**a
        return (float(np.sum(mu * (p1 - p3))) / l1, float(np.sum(mu * (p2 - p3))) / l2,
                float(np.sum(mu * ((a - 1) * p2 + (a + 1) * p3))) / l2**2)

    def elastic(self, l1, l2, e1, e2):
        """Branch elastic stretches squared (x1^2, x2^2, x3^2), arrays (N,)."""
        x1 = l1 * np.exp(-e1)
        x2 = l2 * np.exp(-e2)
        x3 = np.exp(e1 + e2) / (l1 * l2)
        return x1 * x1, x2 * x2, x3 * x3

    def F(self, l1, l2, D, e1, e2):
        """Free energy per reference volume [J/m^3], branch springs included."""
        q1, q2, q3 = self.elastic(l1, l2, e1, e2)
        wb = float(np.sum(self.G / 2 * (q1 + q2 + q3 - 3.0))) if self.N else 0.0
        return self.W(l1, l2) + wb + D * D / (2 * self.eps * l1**2 * l2**2)

    def stresses(self, l1, l2, D, e1, e2):
        """(s1, s2) nominal [Pa]: equilibrium spring + branches - Maxwell."""
        W1, W2, _ = self.W_k(l1, l2)
        if self.N:
            q1, q2, q3 = self.elastic(l1, l2, e1, e2)
            b1 = float(np.sum(self.G * (q1 - q3))) / l1
            b2 = float(np.sum(self.G * (q2 - q3))) / l2
        else:
            b1 = b2 = 0.0
        mx = D * D / (self.eps * l1**2 * l2**2)
        return W1 + b1 - mx / l1, W2 + b2 - mx / l2

    def s2_parts(self, l1, l2, D, e1, e2):
        """The three parts of s2 (spring, branches, Maxwell) for a stress scale."""
        _, W2, _ = self.W_k(l1, l2)
        if self.N:
            q1, q2, q3 = self.elastic(l1, l2, e1, e2)
            b2 = float(np.sum(self.G * (q2 - q3))) / l2
        else:
            b2 = 0.0
        return W2, b2, -D * D / (self.eps * l1**2 * l2**3)

    def lam2(self, l1, D, e1, e2, guess=None):
        """Transverse stretch: c (pure shear) or the unique root of s2 = 0 (uniaxial), by brentq."""
        if not self.free:
            return self.d.c

        def s2(l2):
            return self.stresses(l1, l2, D, e1, e2)[1]

        g = guess if guess is not None else (self._l2_guess or l1**-0.5)
        lo, hi = g * (1 - 1e-3), g * (1 + 1e-3)
        flo, fhi = s2(lo), s2(hi)
        k = 0
        while flo > 0:
            hi, fhi = lo, flo
            lo = lo / (1.5 + k)
            flo = s2(lo)
            k += 1
            if k > 200:
                raise RuntimeError("no bracket for lambda2 (low side)")
        k = 0
        while fhi < 0:
            lo, flo = hi, fhi
            hi = hi * (1.5 + k)
            fhi = s2(hi)
            k += 1
            if k > 200:
                raise RuntimeError("no bracket for lambda2 (high side)")
        if flo == 0:
            r = lo
        elif fhi == 0:
            r = hi
        else:
            r = brentq(s2, lo, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=200)
        self._l2_guess = r
        return r

    def phi(self, l1, l2, D):
        return self.d.L3 * D / (self.eps * l1**2 * l2**2)

    def true_field(self, l1, l2, D):
        return D / (self.eps * l1 * l2)

    def sigma(self, E):
        if self.m.sigma0 == 0.0:
            return 0.0
        return self.m.sigma0 * math.exp(abs(E) / self.m.Ec)

    # --- the ODE of a leg in time ----------------------------------------------------------------
    # y = [e_1 (N), e_2 (N), D, mech, visc, leak]   (energies per reference volume)
    def rhs(self, t, y, leg, open_circuit):
        self.nfev += 1
        N = self.N
        e1, e2, D = y[:N], y[N:2 * N], y[2 * N]
        l1, l1dot = self.ramp(t, leg)
        l2 = self.lam2(l1, D, e1, e2)
        s1, _ = self.stresses(l1, l2, D, e1, e2)
        dy = np.zeros_like(y)
        if N:
            q1, q2, q3 = self.elastic(l1, l2, e1, e2)
            dy[:N] = (2 * q1 - q2 - q3) / (6 * self.tau)
            dy[N:2 * N] = (2 * q2 - q1 - q3) / (6 * self.tau)
            mean = (q1 + q2 + q3) / 3
            dy[2 * N + 2] = float(np.sum(self.G / (2 * self.tau) * ((q1 - mean)**2 + (q2 - mean)**2 + (q3 - mean)**2)))
        E = self.true_field(l1, l2, D)
        sig = self.sigma(E)
        if open_circuit and D != 0.0:
            dy[2 * N] = -sig * D / self.eps
            dy[2 * N + 3] = sig * E * E
        dy[2 * N + 1] = s1 * l1dot
        return dy

    def _atol(self, D_scale):
        N = self.N
        a = np.empty(2 * N + 4)
        a[:2 * N] = self.atol_factor * self.rtol * 1.0
        a[2 * N] = self.atol_factor * self.rtol * max(D_scale, 1e-12)
        a[2 * N + 1:] = self.atol_factor * self.rtol * max(self.stress_scale, 1.0)
        return a

    def run_leg(self, leg, e, D, dense=False):
        t0, t1 = (0.0, self.ts) if leg == "up" else (self.ts, self.T)
        y0 = np.concatenate([e[0], e[1], [D, 0.0, 0.0, 0.0]])
        D_scale = abs(D) if D else self._D_scale()
        l1s = self.ramp(t0, leg)[0]
        self._l2_guess = self.lam2(l1s, D, e[0], e[1], guess=self._l2_guess or l1s**-0.5) if self.free else None
        sol = solve_ivp(self.rhs, (t0, t1), y0, method=self.method, rtol=self.rtol, atol=self._atol(D_scale),
                        args=(leg, leg == "down"), dense_output=dense)
        if not sol.success:
            raise RuntimeError(sol.message)
        return sol

    def _D_scale(self):
        d = self.d
        return self.eps * d.lam_m**2 * (d.c if not self.free else d.lam_m**-0.5)**2 * d.phi_in / d.L3

    # --- the instantaneous legs ---------------------------------------------------------------------
    def prime(self, l1, e):
        """D at c (phi = phi_in at l1, xi frozen), l2 before and after."""
        e1, e2 = e
        d = self.d
        l2b = self.lam2(l1, 0.0, e1, e2, guess=l1**-0.5)
        if not self.free:
            return self.eps * l1**2 * d.c**2 * d.phi_in / d.L3, l2b, l2b
        guess = [l2b]

        def g(D):
            l2 = self.lam2(l1, D, e1, e2, guess=guess[0])
            guess[0] = l2
            return self.phi(l1, l2, D) - d.phi_in

        D0 = self.eps * l1**2 * l2b**2 * d.phi_in / d.L3
        lo, glo = D0, g(D0)
        assert glo <= 0
        for _ in range(20000):
            hi = lo * 1.005
            ghi = g(hi)
            if ghi > 0:
                break
            if ghi < glo:
                raise RuntimeError("pull-in during priming: phi(D) peaks below phi_in")
            lo, glo = hi, ghi
        else:
            raise RuntimeError("no priming root")
        Dc = brentq(g, lo, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=200)
        l2c = self.lam2(l1, Dc, e1, e2, guess=guess[0])
        h = 1e-6 * Dc
        if not (g(Dc + h) - g(Dc - h) > 0):
            raise RuntimeError("unstable priming state (dphi/dD <= 0)")
        return Dc, l2b, l2c

    def charging_quad(self, l1, e, D0, D1):
        """V0 int_{D0}^{D1} E_nom(D, l2(D)) dD at fixed l1, xi frozen (independent of the F difference)."""
        e1, e2 = e

        def En(D):
            l2 = self.lam2(l1, D, e1, e2)
            return D / (self.eps * l1**2 * l2**2)

        v, _ = quad(En, D0, D1, epsabs=0, epsrel=1e-13, limit=200)
        return self.d.V0 * v

    # --- one cycle ------------------------------------------------------------------------------------
    def cycle(self, e_a, record=False, dense=False):
        """One cycle from ln xi at a (array (2, N)).  Returns e after the cycle, and a list of LegResult."""
        d, V0, N = self.d, self.d.V0, self.N
        e_a = np.asarray(e_a, float).reshape(2, N)
        legs = []
        # a -> b
        l2a = self.lam2(d.lam_min, 0.0, *e_a, guess=d.lam_min**-0.5)
        sol = self.run_leg("up", e_a, 0.0, dense)
        y = sol.y[:, -1]
        e_b = np.vstack([y[:N], y[N:2 * N]])
        l2b0 = self.lam2(d.lam_m, 0.0, *e_b, guess=d.lam_m**-0.5)
        if record:
            legs.append(LegResult("a->b", V0 * y[2 * N + 1], 0.0, V0 * y[2 * N + 2], V0 * y[2 * N + 3],
                                  V0 * self.F(d.lam_min, l2a, 0.0, *e_a), V0 * self.F(d.lam_m, l2b0, 0.0, *e_b),
                                  dict(l1=d.lam_min, l2=l2a, D=0.0, e=e_a), dict(l1=d.lam_m, l2=l2b0, D=0.0, e=e_b),
                                  sol))
        # b -> c
        Dc, l2b, l2c = self.prime(d.lam_m, e_b)
        if record:
            Fb, Fc = V0 * self.F(d.lam_m, l2b, 0.0, *e_b), V0 * self.F(d.lam_m, l2c, Dc, *e_b)
            legs.append(LegResult("b->c", 0.0, Fc - Fb, 0.0, 0.0, Fb, Fc, dict(l1=d.lam_m, l2=l2b, D=0.0, e=e_b),
                                  dict(l1=d.lam_m, l2=l2c, D=Dc, e=e_b),
                                  extra=dict(prime_quad_J=self.charging_quad(d.lam_m, e_b, 0.0, Dc))))
        # c -> d
        self._l2_guess = l2c
        sol = self.run_leg("down", e_b, Dc, dense)
        y = sol.y[:, -1]
        e_d = np.vstack([y[:N], y[N:2 * N]])
        Dd = y[2 * N]
        l2d = self.lam2(d.lam_min, Dd, *e_d, guess=l2c * (d.lam_m / d.lam_min) ** 0.5)
        if record:
            legs.append(LegResult("c->d", V0 * y[2 * N + 1], 0.0, V0 * y[2 * N + 2], V0 * y[2 * N + 3],
                                  V0 * self.F(d.lam_m, l2c, Dc, *e_b), V0 * self.F(d.lam_min, l2d, Dd, *e_d),
                                  dict(l1=d.lam_m, l2=l2c, D=Dc, e=e_b), dict(l1=d.lam_min, l2=l2d, D=Dd, e=e_d),
                                  sol))
            # d -> a
            l2a1 = self.lam2(d.lam_min, 0.0, *e_d, guess=l2d)
            Fd, Fa = V0 * self.F(d.lam_min, l2d, Dd, *e_d), V0 * self.F(d.lam_min, l2a1, 0.0, *e_d)
            legs.append(LegResult("d->a", 0.0, Fa - Fd, 0.0, 0.0, Fd, Fa, dict(l1=d.lam_min, l2=l2d, D=Dd, e=e_d),
                                  dict(l1=d.lam_min, l2=l2a1, D=0.0, e=e_d),
                                  extra=dict(discharge_quad_J=self.charging_quad(d.lam_min, e_d, Dd, 0.0))))
        return e_d, legs

    # --- steady state ------------------------------------------------------------------------------
    def _linear_guess(self):
        """Steady start of linear Maxwell elements per direction (small strains: d e_k/dt = (ln l_k - e_k)/tau,
        ln l_k linear in time on each leg, taken from the D = 0 kinematics): a start for Newton."""
        d = self.d
        tau = self.tau
        out = []
        for k in (0, 1):
            if k == 0:
                lo, hi = math.log(d.lam_min), math.log(d.lam_m)
            else:
                lo = math.log(d.c if not self.free else d.lam_min**-0.5)
                hi = math.log(d.c if not self.free else d.lam_m**-0.5)
            t1, t2 = self.ts, self.T - self.ts
            # e(t) solves e' = (L(t) - e)/tau with L linear; steady periodic solution at a (t = 0)
            r1, r2 = (hi - lo) / t1, (lo - hi) / t2
            E1, E2 = np.exp(-t1 / tau), np.exp(-t2 / tau)
            # lag g = L - e obeys g' = r - g/tau: g(t1) = r1 tau + (g0 - r1 tau) E1, then g(T) likewise
            # with g continuous (L continuous): g0 = r2 tau + (g(t1) - r2 tau) E2
            g0 = (r2 * tau * (1 - E2) + E2 * r1 * tau * (1 - E1)) / (1 - E1 * E2)
            out.append(lo - g0)
        return np.vstack(out)

    def steady_state(self, tol=1e-12, max_newton=30, h=1e-6, start=None, max_repeat=2000):
        N = self.N
        if N == 0:
            return np.zeros((2, 0)), dict(iterations=0, cycle_maps=0, change=0.0, method="none")
        e = self._linear_guess() if start is None else np.asarray(start, float).reshape(2, N)
        x = e.ravel()
        nmap = 0

        def P(x):
            nonlocal nmap
            nmap += 1
            return self.cycle(x.reshape(2, N))[0].ravel()

        def jac(x, Px):
            J = np.empty((x.size, x.size))
            for j in range(x.size):
                xp = x.copy()
                xp[j] += h
                J[:, j] = (P(xp) - Px) / h
            return J

        Px = P(x)
        r = Px - x
        J = None
        hist = []
        for it in range(1, max_newton + 1):
            change = np.max(np.abs(r))
            hist.append(change)
            if change < tol:
                return Px.reshape(2, N), dict(iterations=it - 1, cycle_maps=nmap, change=change, method="newton",
                                              history=hist)
            if J is None or (len(hist) > 1 and hist[-1] > 0.1 * hist[-2]):
                J = jac(x, Px)
                M = J - np.eye(x.size)
            step = np.linalg.solve(M, r)
            x = x - np.clip(step, -1.0, 1.0)
            Px = P(x)
            r = Px - x
        # fall back: repetition
        for k in range(max_repeat):
            x = Px
            Px = P(x)
            change = np.max(np.abs(Px - x))
            if change < tol:
                return Px.reshape(2, N), dict(iterations=max_newton + k + 1, cycle_maps=nmap, change=change,
                                              method="newton+repetition", history=hist)
        return Px.reshape(2, N), dict(iterations=max_newton + max_repeat, cycle_maps=nmap, change=change,
                                      method="not converged", history=hist)

    # --- the whole computation -----------------------------------------------------------------------
    def run(self, dense=False, steady=None):
        e_a, info = self.steady_state() if steady is None else (steady, dict(iterations=0, cycle_maps=0))
        e_end, legs = self.cycle(e_a, record=True, dense=dense)
        mech = sum(L.mechanical_J for L in legs)
        elec = sum(L.electrical_J for L in legs)
        visc = sum(L.viscous_J for L in legs)
        leak = sum(L.leakage_J for L in legs)
        scale = sum(abs(L.mechanical_J) + abs(L.electrical_J) for L in legs) + visc + leak
        d = self.d
        c, dd = legs[1].state_end, legs[2].state_end
        return dict(
            harvested_J=-elec, mechanical_net_J=mech, electrical_net_J=elec, viscous_J=visc, leakage_J=leak,
            cycle_residual=(mech + elec - visc - leak) / scale,
            F_change_J=legs[-1].F_end_J - legs[0].F_start_J,
            legs=legs, e_a=e_a, e_after=e_end, steady=info,
            charge_c_C=c["D"] * d.L1 * d.L2, voltage_c_V=self.phi(c["l1"], c["l2"], c["D"]),
            voltage_d_V=self.phi(dd["l1"], dd["l2"], dd["D"]), lam2=dict(a=legs[0].state_start["l2"],
                                                                       b=legs[1].state_start["l2"],
                                                                       c=c["l2"], d=dd["l2"]),
            efficiency=-elec / mech if mech > 0 else np.nan, power_W=-elec * d.frequency)


def run_design(material, design, **kw):
    return Reference(material, design, **kw).run()


#: the designs of tests/test_uniaxial_time.py: the uniaxial example film (configs/vhb4910_viscoelastic.toml with
#: loading = "uniaxial"), the constant-charge cycle, (lambda_m, phi_in [V], frequency [Hz])
DESIGNS = [(2.75, 500.0, 0.05), (3.0, 1000.0, 5.0), (3.25, 2000.0, 0.2), (3.5, 3000.0, 1.0), (4.0, 4000.0, 0.5),
           (4.5, 5000.0, 2.0), (5.0, 4000.0, 0.1), (4.0, 1000.0, 1.0)]


def main():
    """Print the reference numbers of DESIGNS (harvest, viscous and leakage dissipation [J], lambda2 at a, b,
    c, d), as tests/test_uniaxial_time.py keeps them (about 5 s a design)."""
    for lam_m, phi, f in DESIGNS:
        material, design = load(ROOT / "configs" / "vhb4910_viscoelastic.toml", lam_m=lam_m, phi_in=phi, frequency=f,
                                mode="uniaxial")
        r = run_design(material, design)
        l2 = r["lam2"]
        print(f"    ({lam_m}, {phi}, {f}, {float(r['harvested_J'])!r}, {float(r['viscous_J'])!r}, {float(r['leakage_J'])!r},")
        print(f"     ({l2['a']!r}, {l2['b']!r}, {l2['c']!r}, {l2['d']!r})),")


if __name__ == "__main__":
    main()
