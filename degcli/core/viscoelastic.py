"""Dissipation in the film: viscoelastic branches and field-dependent leakage (MODEL.md section 7).

Viscoelastic branches (Zhao, Koh & Suo 2011; Foo, Cai, Koh, Bauer & Suo, J. Appl. Phys. 111,
034102, 2012): besides the equilibrium spring ``W_eq`` (any hyperelastic model), branch i is a
neo-Hookean spring of shear modulus ``G_i`` in series with a dashpot of relaxation time ``tau_i``.
Its viscous stretch ``xi_i`` leaves the elastic stretch ``x_i = lam / xi_i`` in plane (equal-biaxial,
incompressible). The state is carried as ``e_i = ln xi_i``:

    W_i   = G_i/2 (2 x_i^2 + x_i^-4 - 3)                         [J/m^3]
    s_i   = (1/2) dW_i/dlam = G_i (x_i - x_i^-5) / xi_i           [Pa]
    de_i/dt = (x_i^2 - x_i^-4) / (6 tau_i)                        [1/s]
    dissipation rate = G_i (x_i^2 - x_i^-4)^2 / (3 tau_i) >= 0    [W/m^3]

Leakage (Foo et al. 2012): the film conducts through its thickness with the true current density
``j = sigma(E) E``, ``sigma(E) = sigma_0 exp(|E| / E_c)``. Per reference area and volume:

    dD/dt (from leakage)  = -j lam^2 = -sigma(E) D / eps         [C/(m^2 s)]
    dissipation rate      = j E = sigma(E) E^2 >= 0              [W/m^3]

In the other load cases a tensile test uses (``deg fit viscoelastic``) the same branch has, with
``q`` = 1 (uniaxial), 2 (pure shear), 4 (equal-biaxial) and the nominal stress of that case:

    s_i     = G_i (x_i - x_i^-(q+1)) / xi_i
    de_i/dt = (x_i^2 - x_i^-q) / ((q + 2) tau_i)

the flow that dissipates (its rate is the driving force -dW_i/de_i over (q + 2) G_i tau_i), and that
is a linear Maxwell element of relaxation time tau_i at small strains.

Arrays broadcast; branch arrays carry the branch axis last, ``(designs, branches)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .arrays import sum_last


def _a(x):
    return np.asarray(x, dtype=float)


#: the exponent q of each load case's branch law (see the module's docstring)
LOAD_CASE_Q = {"uniaxial": 1.0, "planar": 2.0, "biaxial": 4.0}


def branch_stress_per_modulus(x, e, case="biaxial"):
    """A branch's nominal stress per unit shear modulus, (x - x^-(q+1)) / xi [-]."""
    q = LOAD_CASE_Q[case]
    return (x - x ** -(q + 1.0)) * np.exp(-e)


def branch_flow(x, tau, case="biaxial"):
    """de/dt = (x^2 - x^-q) / ((q + 2) tau) [1/s] and its derivative in e = ln xi [1/s]
    (x = lam / xi, so dx/de = -x)."""
    q = LOAD_CASE_Q[case]
    k = 1.0 / ((q + 2.0) * tau)
    x2 = x * x
    xq = 1.0 / (x2 * x2) if q == 4.0 else (1.0 / x2 if q == 2.0 else 1.0 / x)  # x^-q, without pow
    return (x2 - xq) * k, -(2.0 * x2 + q * xq) * k


@dataclass(frozen=True)
class Branches:
    """Viscoelastic branches of a batch: shear moduli G_i [Pa] and relaxation times tau_i [s], arrays
    of shape (branches,) or (designs, branches). No branch (shape (..., 0)) is an elastic film."""

    shear_moduli_Pa: np.ndarray
    relaxation_times_s: np.ndarray

    def __post_init__(self):
        G, tau = np.atleast_1d(_a(self.shear_moduli_Pa)), np.atleast_1d(_a(self.relaxation_times_s))
        object.__setattr__(self, "shear_moduli_Pa", G)
        object.__setattr__(self, "relaxation_times_s", tau)

    @property
    def count(self) -> int:
        return int(np.shape(self.shear_moduli_Pa)[-1])

    @property
    def active(self) -> np.ndarray:
        """Per design (or scalar), whether any branch has a spring."""
        return np.any(self.shear_moduli_Pa > 0, axis=-1)

    def take(self, idx) -> "Branches":
        def pick(x):
            return x[idx] if x.ndim > 1 else x

        return Branches(pick(self.shear_moduli_Pa), pick(self.relaxation_times_s))

    paired = False

    def relaxed(self, lam):
        """ln xi of a branch relaxed at stretch lam: xi = lam (n, N)."""
        return np.log(_a(lam))[..., None] * np.ones(self.count)

    def transverse_stress(self, lam, e):
        """Along 2: the same as along 1 (equal-biaxial) [Pa]."""
        return self.stress(lam, e)

    def stresses(self, lam, e):
        """(along 1, along 2) [Pa]: one evaluation, the same stress twice."""
        s = self.stress(lam, e)
        return s, s

    def work_stress(self, lam, e):
        """The branches' part of dW/dlam, 2 s [Pa] (both in-plane directions work)."""
        return 2.0 * self.stress(lam, e)

    def work_of(self, lam, s1, s2):
        """The branches' part of dW/dlam from their stresses along 1 and 2, s1 + s2 [Pa]."""
        return s1 + s2

    def state_values(self, lam, e):
        """(stress along 1 [Pa], along 2 [Pa], dissipation rate [W/m^3]) from one evaluation of the elastic
        stretches; zeros without branches."""
        if not self.count:
            zero = 0.0 * _a(lam)
            return zero, zero, zero
        return self._values(lam, e)

    def _values(self, lam, e):
        s, v = self.stress_and_dissipation(lam, e)
        return s, s, v

    def _x(self, lam, e):
        """Elastic stretch of each branch, x = lam / xi [-], for lam (...,) and e = ln xi (..., N)."""
        return np.exp(np.log(_a(lam))[..., None] - _a(e))

    def stress(self, lam, e):
        """Sum over branches of s_i = G_i (x_i - x_i^-5) / xi_i = G_i (x_i^2 - x_i^-4) / lam [Pa]
        (1 / xi_i = x_i / lam: no second exponential)."""
        return self.stress_and_dissipation(lam, e)[0]

    def stress_and_dissipation(self, lam, e):
        """(sum of s_i [Pa], the dissipation rate [W/m^3]) from one evaluation of the elastic stretches."""
        x = self._x(lam, e)
        x2 = x * x
        d = x2 - 1.0 / (x2 * x2)  # x^2 - x^-4, without pow
        G = self.shear_moduli_Pa
        return (sum_last(G * d) / _a(lam),
                sum_last(G * (d * d) / (3.0 * self.relaxation_times_s)))

    def stress_derivative(self, lam, e):
        """d(sum s_i)/dlam at fixed viscous stretches [Pa]: G_i (1 + 5 x_i^-6) / xi_i^2 > 0."""
        x = self._x(lam, e)
        return sum_last(self.shear_moduli_Pa * (1.0 + 5.0 * x**-6.0) * np.exp(-2.0 * _a(e)))

    def strain_energy(self, lam, e):
        """Sum over branches of W_i = G_i/2 (2 x_i^2 + x_i^-4 - 3) [J/m^3]."""
        x = self._x(lam, e)
        return sum_last(0.5 * self.shear_moduli_Pa * (2.0 * x**2 + x**-4.0 - 3.0))

    def flow_rate(self, lam, e):
        """de_i/dt = (x_i^2 - x_i^-4) / (6 tau_i) [1/s], and its derivative in e_i [1/s]:
        -(2 x_i^2 + 4 x_i^-4) / (6 tau_i) (negative: the flow relaxes the branch)."""
        return branch_flow(self._x(lam, e), self.relaxation_times_s)

    def flow_rate_lam_derivative(self, lam, e):
        """d(de_i/dt)/dlam at fixed e_i [1/s]: (2 x_i^2 + 4 x_i^-4) / (6 tau_i lam)."""
        x = self._x(lam, e)
        return (2.0 * x**2 + 4.0 * x**-4.0) / (6.0 * self.relaxation_times_s * _a(lam)[..., None])

    def dissipation_rate(self, lam, e):
        """Sum over branches of G_i (x_i^2 - x_i^-4)^2 / (3 tau_i) [W/m^3], >= 0."""
        return self.stress_and_dissipation(lam, e)[1]


@dataclass(frozen=True)
class PlanarBranches(Branches):
    """The branches of a film whose transverse stretch lambda2 is not lambda1 (MODEL.md section 9, in time):
    each branch carries two viscous stretches, xi_i1 and xi_i2 (xi_i3 = 1 / (xi_i1 xi_i2)), and flows
    isotropically. The state is e = ln xi of shape (designs, 2 N): the N branches' ln xi_1, then their ln xi_2.
    ``loading`` gives lambda2 of the driven stretch (``core.kinematics``).

        x_ik = lambda_k / xi_ik,  W_i = G_i/2 (x_i1^2 + x_i2^2 + x_i3^2 - 3)
        s_k += G_i (x_ik^2 - x_i3^2) / lambda_k                         (k = 1, 2)
        d ln xi_ik / dt = (2 x_ik^2 - x_ij^2 - x_il^2) / (6 tau_i)     (k = 1, 2)
        dissipation rate = G_i / (2 tau_i) sum_k (x_ik^2 - mean_k x_ik^2)^2 >= 0

    With xi_i1 = xi_i2 and lambda2 = lambda1 it is :class:`Branches` (section 7) exactly."""

    loading: object = None

    paired = True

    def take(self, idx) -> "PlanarBranches":
        def pick(x):
            return x[idx] if x.ndim > 1 else x

        return PlanarBranches(pick(self.shear_moduli_Pa), pick(self.relaxation_times_s), self.loading.take(idx))

    def relaxed(self, lam):
        """ln xi of a branch relaxed at driven stretch lam: xi_k = lambda_k (n, 2 N), lambda2 the uncharged film's
        (a free width's too: relaxed branches carry no stress)."""
        lam = _a(lam)
        l2 = self.loading.uncharged_transverse(lam)
        N = self.count
        return np.concatenate([np.log(lam)[..., None] * np.ones(N), np.log(l2)[..., None] * np.ones(N)], axis=-1)

    def drive_logs(self, lam):
        """(ln lambda1, ln lambda2) at driven stretches lam: what the flow reads of the stretch."""
        lam = _a(lam)
        return np.log(lam), np.log(self.loading.transverse_stretch(lam))

    def _squares(self, lam, e):
        """x_1^2, x_2^2, x_3^2 of each branch (..., N) for lam (...,) and e (..., 2 N)."""
        lam, e = _a(lam), _a(e)
        N = self.count
        l2 = self.loading.transverse_stretch(lam)
        e1, e2 = e[..., :N], e[..., N:]
        x1 = np.exp(2.0 * (np.log(lam)[..., None] - e1))
        x2 = np.exp(2.0 * (np.log(l2)[..., None] - e2))
        return x1, x2, 1.0 / (x1 * x2)

    def stress(self, lam, e):
        """The branches' nominal stress along 1, sum G_i (x_i1^2 - x_i3^2) / lambda1 [Pa]."""
        x1, _, x3 = self._squares(lam, e)
        return sum_last(self.shear_moduli_Pa * (x1 - x3)) / _a(lam)

    def transverse_stress(self, lam, e):
        """The branches' nominal stress along 2, sum G_i (x_i2^2 - x_i3^2) / lambda2 [Pa]."""
        _, x2, x3 = self._squares(lam, e)
        return sum_last(self.shear_moduli_Pa * (x2 - x3)) / self.loading.transverse_stretch(lam)

    def stresses(self, lam, e):
        """(along 1, along 2) [Pa] from one evaluation of the elastic stretches."""
        return self._stresses_of(lam, *self._squares(lam, e))

    def _stresses_of(self, lam, x1, x2, x3):
        G = self.shear_moduli_Pa
        return (sum_last(G * (x1 - x3)) / _a(lam),
                sum_last(G * (x2 - x3)) / self.loading.transverse_stretch(lam))

    def _dissipation_of(self, x1, x2, x3):
        m = (x1 + x2 + x3) / 3.0
        return sum_last(self.shear_moduli_Pa / (2.0 * self.relaxation_times_s)
                        * ((x1 - m) ** 2 + (x2 - m) ** 2 + (x3 - m) ** 2))

    def transverse_stiffness(self, lam, e):
        """d(the branches' stress along 2)/dlambda2 at fixed lambda1 and viscous stretches [Pa]:
        sum G_i (x_i2^2 + 3 x_i3^2) / lambda2^2 > 0."""
        _, x2, x3 = self._squares(lam, e)
        return sum_last(self.shear_moduli_Pa * (x2 + 3.0 * x3)) / self.loading.transverse_stretch(lam) ** 2

    def work_stress(self, lam, e):
        """The branches' part of dW/dlambda1 along the loading mode, s1 + s2 lambda2' [Pa]."""
        return self.work_of(lam, *self.stresses(lam, e))

    def work_of(self, lam, s1, s2):
        """The branches' part of dW/dlambda1 from their stresses along 1 and 2, s1 + s2 lambda2' [Pa]."""
        return s1 + s2 * self.loading.transverse(_a(lam))[1]

    def _values(self, lam, e):
        squares = self._squares(lam, e)
        return (*self._stresses_of(lam, *squares), self._dissipation_of(*squares))

    def strain_energy(self, lam, e):
        """sum G_i/2 (x_i1^2 + x_i2^2 + x_i3^2 - 3) [J/m^3]."""
        x1, x2, x3 = self._squares(lam, e)
        return sum_last(0.5 * self.shear_moduli_Pa * (x1 + x2 + x3 - 3.0))

    def stress_and_dissipation(self, lam, e):
        """(the branches' stress along 1 [Pa], the dissipation rate [W/m^3])."""
        s1, _, v = self._values(lam, e)
        return s1, v

    def dissipation_rate(self, lam, e):
        """sum G_i / (2 tau_i) sum_k (x_ik^2 - mean)^2 [W/m^3], >= 0."""
        return self._dissipation_of(*self._squares(lam, e))

    def flow(self, lam, e):
        """d e / dt (.., 2 N) and its Jacobian per branch, the blocks (J11, J12, J21, J22) (..., N) [1/s]
        (x_k^2 falls as e_k rises: dx_k^2/de_k = -2 x_k^2; x_3^2 rises with both: +2 x_3^2)."""
        x1, x2, x3 = self._squares(lam, e)
        k = 1.0 / (6.0 * self.relaxation_times_s)
        f1 = (2.0 * x1 - x2 - x3) * k
        f2 = (2.0 * x2 - x1 - x3) * k
        J11 = (-4.0 * x1 - 2.0 * x3) * k
        J12 = (2.0 * x2 - 2.0 * x3) * k
        J21 = (2.0 * x1 - 2.0 * x3) * k
        J22 = (-4.0 * x2 - 2.0 * x3) * k
        return np.concatenate([f1, f2], axis=-1), (J11, J12, J21, J22)


@dataclass(frozen=True)
class Leakage:
    """Leakage through the film: sigma(E) = sigma_0 exp(|E| / E_c). sigma_0 [S/m] (0: none),
    field_scale_V_per_m E_c [V/m]; arrays over a batch or scalars."""

    sigma_0_S_per_m: np.ndarray
    field_scale_V_per_m: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "sigma_0_S_per_m", _a(self.sigma_0_S_per_m))
        object.__setattr__(self, "field_scale_V_per_m", _a(self.field_scale_V_per_m))

    @property
    def active(self) -> np.ndarray:
        return self.sigma_0_S_per_m > 0

    def take(self, idx) -> "Leakage":
        def pick(x):
            return x[idx] if x.ndim else x

        return Leakage(pick(self.sigma_0_S_per_m), pick(self.field_scale_V_per_m))

    def conductivity(self, E):
        """sigma(E) [S/m] at the true field E [V/m]."""
        return self.sigma_0_S_per_m * np.exp(np.abs(_a(E)) / self.field_scale_V_per_m)

    def current_density(self, E):
        """j = sigma(E) E [A/m^2] (through the current area)."""
        return self.conductivity(E) * _a(E)

    def dissipation_rate(self, E):
        """j E = sigma(E) E^2 [W/m^3] per reference volume (the film is incompressible), >= 0."""
        return self.conductivity(E) * _a(E) ** 2

    def displacement_rate(self, areal_stretch, D, eps):
        """dD/dt from leakage, -sigma(E) D / eps [C/(m^2 s)], and its derivative in D [1/s]:
        -(sigma/eps) (1 + |E|/E_c), with E = D / (eps a), a = lambda1 lambda2 the areal stretch (lam^2
        equal-biaxially)."""
        D = _a(D)
        E = D / (eps * _a(areal_stretch))
        sig = self.conductivity(E)
        return -sig * D / eps, -(sig / eps) * (1.0 + np.abs(E) / self.field_scale_V_per_m)
