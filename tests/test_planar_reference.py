"""An independent reference for the pure-shear loading mode (MODEL.md sections 2-5, 8, 9).

Everything physical here is written from MODEL.md with numpy/scipy alone: the free energy
F(l1, l2, D) = W(l1, l2) + D^2 / (2 eps l1^2 l2^2), its derivatives, the limit curves, the seed cycle's
open-circuit events and its edge path, the textbook closed forms, the envelope and the pull-in voltage.
degcli is used only to build inputs (make_membrane, PureShear, CycleSpec) and to read its results, so a
mistake shared by degcli's physics and this file would have to be made twice, independently.

Designs come from fixed numpy seeds and deterministic loops (no hypothesis): same examples every run.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq, minimize_scalar

from conftest import make_membrane
from degcli.core.cycles import CycleSpec, run_cycle
from degcli.core.envelope import envelope_energy_J
from degcli.core.kinematics import PureShear
from degcli.core.margins import pull_in

# --- the seed film's constants (MODEL.md sections 2-4), SI ---------------------------------------------
EPS = 4.832e-11                                           # F/m
L1, L2, L3 = 0.04, 0.04, 1e-3                             # m
A0, V0 = L1 * L2, L1 * L2 * L3
BD = np.array([-0.16667, 2.5257, 9.7024, 16.4]) * 1e6     # E_B polynomial, highest power first, V/m
OGDEN = ("ogden", {"mu": [29.54e3], "alpha": [1.615]})
NEO = ("neo_hookean", {"mu": 2e4})
GENT = ("gent", {"mu": 2e4, "Jlim": 120.0})
MOONEY = ("mooney_rivlin", {"C10": 8e3, "C01": 1.5e3})
SHAPES = ("seed", "constant_charge", "constant_voltage", "constant_field", "envelope")


# --- my own hyperelasticity: W(l1, l2) with l3 = 1 / (l1 l2) (MODEL.md section 9) ------------------------
def W(model, p, l1, l2):
    l3 = 1.0 / (l1 * l2)
    if model == "ogden":
        return sum(m / a * (l1**a + l2**a + l3**a - 3.0) for m, a in zip(p["mu"], p["alpha"]))
    I1 = l1**2 + l2**2 + l3**2
    if model == "neo_hookean":
        return p["mu"] / 2.0 * (I1 - 3.0)
    if model == "gent":
        return -(p["mu"] * p["Jlim"] / 2.0) * np.log(1.0 - (I1 - 3.0) / p["Jlim"])
    if model == "mooney_rivlin":
        I2 = l1**-2.0 + l2**-2.0 + l3**-2.0
        return p["C10"] * (I1 - 3.0) + p["C01"] * (I2 - 3.0)
    raise KeyError(model)


def W1(model, p, l1, l2):
    """dW/dl1, analytic (Ogden and neo-Hookean: the two films the cycles are checked on)."""
    if model == "ogden":
        return sum(m * (l1 ** (a - 1.0) - l1 ** (-a - 1.0) * l2 ** (-a)) for m, a in zip(p["mu"], p["alpha"]))
    if model == "neo_hookean":
        return p["mu"] * (l1 - l1**-3.0 * l2**-2.0)
    raise KeyError(model)


def W2(model, p, l1, l2):
    return W1(model, p, l2, l1)  # W is symmetric in (l1, l2)


def F(model, p, l1, l2, D):
    """Free energy per reference volume [J/m^3]."""
    return W(model, p, l1, l2) + D**2 / (2.0 * EPS * l1**2 * l2**2)


def s1(model, p, l1, l2, D):
    return W1(model, p, l1, l2) - D**2 / (EPS * l1**3 * l2**2)


def E_B(lam, coeffs=BD):
    return np.polyval(coeffs, lam)


def d5(f, x, h):
    """Five-point central difference f'(x) (4th order)."""
    return (-f(x + 2 * h) + 8 * f(x + h) - 8 * f(x - h) + f(x - 2 * h)) / (12.0 * h)


# --- limits in pure shear as D^2 where each binds (all linear in D^2) -------------------------------------
def limit_sq(model, p, d, x):
    """dict name -> D^2 at which each limit binds at driven stretch x, lambda2 = c held (inf: not set)."""
    c, smin, S, pout = d["c"], d["s_min"], d["safety"], d["phi_out"]
    x = np.asarray(x, float)
    out = {
        # s1 = W_1 - D^2/(eps x^3 c^2) = s_min
        "tension": EPS * x**3 * c**2 * (W1(model, p, x, c) - smin),
        # s2 = W_2 - D^2/(eps x^2 c^3) = s_min (the clamped direction goes slack)
        "transverse_tension": EPS * x**2 * c**3 * (W2(model, p, x, c) - smin),
        # E = D/(eps x c) = E_B(sqrt(x c)) / S
        "breakdown": (EPS * x * c * E_B(np.sqrt(x * c), d.get("bd", BD)) / S) ** 2,
    }
    if np.isfinite(pout):  # phi = L3 D/(eps (x c)^2) = phi_out
        out["output_voltage"] = (EPS * (x * c) ** 2 * pout / L3) ** 2
    return out


def upper_sq(model, p, d, x):
    """D_up^2 = max(0, min over limits) at x (scalar or array) and the label of the binding limit
    (its index in limit_sq's order; -1 where clamped at zero)."""
    lim = limit_sq(model, p, d, x)
    vals = np.array([np.broadcast_to(v, np.shape(x)) for v in lim.values()], float)
    k = np.argmin(vals, axis=0)
    low = np.min(vals, axis=0)
    lab = np.where(low <= 0, -1, k)
    return np.maximum(low, 0.0), (int(lab) if np.ndim(lab) == 0 else lab)


def bisect_change(mode, a, b, tol=1e-14):
    """The point in (a, b) where the piecewise label mode(x) switches (mode(a) != mode(b))."""
    ma = mode(a)
    for _ in range(200):
        if abs(b - a) <= tol * max(1.0, abs(a)):
            break
        mid = 0.5 * (a + b)
        if mode(mid) == ma:
            a = mid
        else:
            b = mid
    return 0.5 * (a + b)


def piecewise_quad(fun, mode, lo, hi, scale, n=4001):
    """integral_lo^hi fun: split at every switch of the label mode(x) (mode takes arrays; switches found on a
    grid, bisected to ~1e-14), then quad per smooth piece. scale: a size of the integrand, for quad's
    absolute tolerance (along a tension curve s1 = s_min is integrated, noise about 0 when s_min = 0)."""
    grid = np.linspace(lo, hi, n)
    labels = np.asarray(mode(grid))
    sw = np.flatnonzero(labels[:-1] != labels[1:])
    cuts = [lo] + [bisect_change(lambda x: int(mode(x)), grid[i], grid[i + 1]) for i in sw] + [hi]
    total = 0.0
    for a, b in zip(cuts[:-1], cuts[1:]):
        if b - a > 1e-12 * (hi - lo):  # a sliver (a label flickering at a corner by rounding) adds nothing
            total += quad(fun, a, b, epsabs=1e-14 * scale * (hi - lo), epsrel=1e-12, limit=200)[0]
    return total, cuts


# --- the seed cycle in pure shear (MODEL.md sections 4 and 9) ----------------------------------------------
def seed_reference(model, p, d, n_scan=20001):
    """(d' stretch, event name, harvested J, mechanical work per leg J [a->b, b->c, c->d', d'->a])."""
    c, lm, lmin, phin = d["c"], d["lambda_m"], d["lambda_min"], d["phi_in"]
    Dm = EPS * (c * lm) ** 2 * phin / L3
    Dm2 = Dm**2
    # c -> d': the first event below lambda_m at fixed D_m; each limit fires where its D^2 falls to D_m^2
    # (scan down from lambda_m for the first sign change, then brentq: the limits need not be monotonic)
    xs = np.linspace(lm, lmin, n_scan)
    lim = limit_sq(model, p, d, xs)
    for k, v in lim.items():
        assert v[0] > Dm2, f"state c already beyond {k}: pick another design"
    ld, event = lmin, "relaxed"
    for k, v in lim.items():
        bad = np.flatnonzero(v <= Dm2)
        if bad.size:
            i = bad[0]
            r = brentq(lambda x, k=k: limit_sq(model, p, d, x)[k] - Dm2, xs[i], xs[i - 1], xtol=1e-15, rtol=1e-15)
            if r > ld:
                ld, event = r, k
    # d' -> a along the edge: D^2(x) = running min, as x falls from d', of D_m^2 and D_up^2 (clamped at 0).
    # The running min over [x, d'] is min(D_m^2, f(x), the local minima of f in (x, d')): find them all.
    f = lambda x: upper_sq(model, p, d, x)[0]  # noqa: E731
    minima = []  # (location, value)
    if ld > lmin:
        g = np.linspace(ld, lmin, n_scan)
        fg = f(g)
        for i in np.flatnonzero((fg[1:-1] < fg[:-2]) & (fg[1:-1] <= fg[2:])) + 1:
            r = minimize_scalar(lambda x: float(f(x)), bounds=(g[i + 1], g[i - 1]), method="bounded",
                                options={"xatol": 1e-13})
            minima.append((r.x, min(float(r.fun), fg[i])))

    def path(x):
        """(D^2 along the edge, label: the binding limit, -1 zero, 100 + j flat at level j) at x (arrays)."""
        x = np.asarray(x, float)
        level, lab_flat = np.full(x.shape, Dm2), np.full(x.shape, 100)
        for j, (xm, v) in enumerate(minima):
            take = (xm >= x) & (v < level)
            level, lab_flat = np.where(take, v, level), np.where(take, 101 + j, lab_flat)
        fx, lab = upper_sq(model, p, d, x)
        on = fx <= level
        return np.where(on, fx, level), np.where(on, lab, lab_flat)

    def s1_edge(x):
        return s1(model, p, x, c, np.sqrt(path(x)[0]))

    scale = abs(W1(model, p, lm, c))
    edge_up = piecewise_quad(s1_edge, lambda x: path(x)[1], lmin, ld, scale)[0] if ld > lmin else 0.0
    w_ab = V0 * (F(model, p, lm, c, 0.0) - F(model, p, lmin, c, 0.0))   # fixed D: dF = s1 dl1
    w_cd = V0 * (F(model, p, ld, c, Dm) - F(model, p, lm, c, Dm))
    w_da = -V0 * edge_up                                              # travelled downward
    works = [w_ab, 0.0, w_cd, w_da]
    return ld, event, sum(works), works


def envelope_reference(model, p, d):
    """V0 integral_{lmin}^{lm} [s1(x, 0) - s1(x, D_up)] dx = V0 integral D_up^2 / (eps c^2 x^3) dx."""
    c = d["c"]
    fun = lambda x: upper_sq(model, p, d, x)[0] / (EPS * c**2 * x**3)  # noqa: E731
    scale = abs(W1(model, p, d["lambda_m"], d["c"]))
    val, _ = piecewise_quad(fun, lambda x: upper_sq(model, p, d, x)[1], d["lambda_min"], d["lambda_m"], scale)
    # brute-force check of the split quadrature: plain quad with limit=200 over the whole range
    plain = quad(fun, d["lambda_min"], d["lambda_m"], limit=200, epsabs=0.0, epsrel=1e-10)[0]
    assert val == pytest.approx(plain, rel=1e-8)
    return V0 * val


# --- designs ---------------------------------------------------------------------------------------------
def designs(seed, n, limits=False):
    """Pure-shear designs within c in [1, 3], lambda_m in [2, 5], lambda_min in [1, 1.5], phi_in in 0.2-3 kV;
    limits=True also draws phi_out, a breakdown safety and s_min (to reach every kind of event)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        lm = rng.uniform(2.0, 5.0)
        d = dict(c=rng.uniform(1.0, 3.0), lambda_m=lm, lambda_min=rng.uniform(1.0, 1.5),
                 phi_in=rng.uniform(200.0, 3000.0), phi_out=np.nan, safety=1.0, s_min=0.0)
        if limits:
            d["phi_out"] = d["phi_in"] * rng.uniform(1.5, 12.0) if rng.uniform() < 0.5 else np.nan
            d["safety"] = rng.uniform(1.0, 3.0)
            d["s_min"] = rng.uniform(0.0, 3e3)
        out.append(d)
    return out


def build(model_params, ds):
    model, params = model_params
    m = make_membrane(model, params, n=len(ds), breakdown_MV=list(ds[0].get("bd", BD) / 1e6))
    m = replace(m, loading=PureShear(np.array([d["c"] for d in ds])))
    arr = lambda k: np.array([d[k] for d in ds])  # noqa: E731
    spec = CycleSpec(lambda_m=arr("lambda_m"), phi_in_V=arr("phi_in"), lambda_min=arr("lambda_min"),
                     phi_out_V=arr("phi_out"), breakdown_safety=arr("safety"), min_stress_Pa=arr("s_min"))
    return m, spec


def _inside(model, p, d):
    Dm2 = (EPS * (d["c"] * d["lambda_m"]) ** 2 * d["phi_in"] / L3) ** 2
    return all(v > Dm2 for v in limit_sq(model, p, d, d["lambda_m"]).values())


CASES = [(name, mp, limits) for name, mp in (("ogden", OGDEN), ("neo_hookean", NEO)) for limits in (False, True)]


def _case_designs(mp, limits, n=20):
    model, p = mp
    ds = [d for d in designs(1234 + 17 * limits + (model == "neo_hookean"), 3 * n, limits) if _inside(model, p, d)]
    return ds[:n]


# --- 1. the seed cycle ------------------------------------------------------------------------------------
@pytest.mark.parametrize("name,mp,limits", CASES, ids=[f"{c[0]}-{'limits' if c[2] else 'plain'}" for c in CASES])
def test_seed_cycle_matches_reference(name, mp, limits):
    model, p = mp
    ds = _case_designs(mp, limits)
    assert len(ds) == 20
    m, spec = build(mp, ds)
    r = run_cycle(m, spec, "seed")
    events = r.event_names()
    bad = []
    for i, d in enumerate(ds):
        ld, ev, harv, works = seed_reference(model, p, d)
        deg_works = [float(leg.mechanical_work_J[i]) for leg in r.legs]
        scale = sum(abs(w) for w in works)
        ok = (events[i] == ev and abs(r.stretch["d_prime"][i] - ld) <= 1e-9 * ld
              and abs(r.harvested_J[i] - harv) <= 1e-6 * abs(harv)
              and all(abs(a - b) <= 1e-7 * scale for a, b in zip(deg_works, works)))
        if not ok:
            bad.append((i, d, (str(events[i]), ev), (float(r.stretch["d_prime"][i]), ld),
                        (float(r.harvested_J[i]), harv), deg_works, works))
    assert not bad, "\n".join(map(str, bad))


def test_seed_check_value_pure_shear_c2():
    """The brief's example: seed film, lambda2 = 2, lambda_m = 4, 1 kV: tension is lost first."""
    model, p = OGDEN
    d = dict(c=2.0, lambda_m=4.0, lambda_min=1.0, phi_in=1000.0, phi_out=np.nan, safety=1.0, s_min=0.0)
    m, spec = build(OGDEN, [d])
    r = run_cycle(m, spec, "seed")
    ld, ev, harv, _ = seed_reference(model, p, d)
    assert r.displacement["c"][0] == pytest.approx(EPS * 64 * 1000 / L3, rel=1e-14)
    assert r.event_names()[0] == ev == "tension"
    assert r.stretch["d_prime"][0] == pytest.approx(ld, rel=1e-10)
    assert r.harvested_J[0] == pytest.approx(harv, rel=1e-8)


def test_every_event_kind_is_exercised():
    """The designs above reach every event (so the seed test checks each branch of the relaxation)."""
    seen = set()
    for _, mp, limits in CASES:
        for d in _case_designs(mp, limits):
            seen.add(seed_reference(*mp, d, n_scan=2001)[1])
    assert {"tension", "transverse_tension", "breakdown", "output_voltage"} <= seen, seen


# a breakdown law that falls steeply with stretch, E_B(u) = 5 ((4 - u)^3 + 1/2) MV/m: D_B = eps x c E_B(sqrt(x c))
# then has a local minimum (c = 3: near x = 4.54), so below d' the edge runs flat at that minimum (the running
# minimum of section 4) instead of following the curve back up. Not a real film: it exercises that rule.
STEEP_BD = np.array([-5.0, 60.0, -240.0, 322.5]) * 1e6


def _steep_designs(seed, n, lo_frac, hi_frac, wider=0.0, narrower=np.inf):
    """Seed Ogden film with STEEP_BD, c in [2.8, 3], lambda_m in [4.8, 5], primed between my local minimum of
    D_B (below lambda_m) and D_B(lambda_m): at fixed charge the film enters breakdown just below lambda_m,
    and (the lower the fraction) leaves it again soon after. Returns designs and each one's window
    (the stretches at which the open-circuit state at D_m would be beyond breakdown)."""
    model, p = OGDEN
    rng = np.random.default_rng(seed)
    ds, windows = [], []
    for _ in range(20 * n):
        d = dict(c=rng.uniform(2.8, 3.0), lambda_m=rng.uniform(4.8, 5.0), lambda_min=rng.uniform(1.0, 1.5),
                 phi_in=1.0, phi_out=np.nan, safety=1.0, s_min=0.0, bd=STEEP_BD)
        x = np.linspace(d["lambda_min"], d["lambda_m"], 20001)
        DB = np.sqrt(limit_sq(model, p, d, x)["breakdown"])
        lo = DB[x > 3.5].min()  # my local minimum of D_B
        Dm = lo + rng.uniform(lo_frac, hi_frac) * (DB[-1] - lo)
        d["phi_in"] = Dm * L3 / (EPS * (d["c"] * d["lambda_m"]) ** 2)
        inside = x[DB < Dm]
        if lo >= 0.999 * DB[-1] or not inside.size:  # no local minimum below lambda_m for this (c, lambda_m)
            continue
        if wider < inside.max() - inside.min() < narrower:  # keep the designs of the window width asked for
            ds.append(d)
            windows.append((inside.min(), inside.max()))
    return ds[:n], windows[:n]


def _check_seed(ds, r, model, p):
    for i, d in enumerate(ds):
        ld, ev, harv, works = seed_reference(model, p, d)
        assert ev == "breakdown"
        assert r.event_names()[i] == ev, (d, ld)
        assert r.stretch["d_prime"][i] == pytest.approx(ld, rel=1e-9), d
        deg_works = [float(leg.mechanical_work_J[i]) for leg in r.legs]
        assert deg_works == pytest.approx(works, rel=1e-7, abs=1e-7 * sum(map(abs, works))), d
        assert r.harvested_J[i] == pytest.approx(harv, rel=1e-6), d


def test_seed_edge_runs_flat_past_a_local_minimum():
    """Wide breakdown windows (>= 0.2 in stretch): d' on the breakdown curve, then the edge follows D_B down
    to its local minimum and runs flat there (D_B rises again as l1 falls)."""
    model, p = OGDEN
    ds, windows = _steep_designs(8, 6, 0.5, 0.95, wider=0.2)
    assert len(ds) == 6
    m, spec = build(OGDEN, ds)
    _check_seed(ds, run_cycle(m, spec, "seed"), model, p)
    env = envelope_energy_J(m, spec)
    for i, d in enumerate(ds):
        assert env[i] == pytest.approx(envelope_reference(model, p, d), rel=1e-8), d


def test_seed_finds_a_narrow_first_event():
    """Narrow windows (< 0.06 in stretch, half a scan interval of 32 points over ~3.6): MODEL.md section 4
    asks for the FIRST event below lambda_m, though the open circuit at D_m passes beyond breakdown only
    over the window (the scan turns back there: the relaxation scans such a design again, finer)."""
    model, p = OGDEN
    ds, windows = _steep_designs(9, 4, 0.02, 0.2, narrower=0.06)
    assert len(ds) == 4
    m, spec = build(OGDEN, ds)
    _check_seed(ds, run_cycle(m, spec, "seed"), model, p)


# --- 2. textbook shapes against closed forms (section 8 with C = eps (c l1)^2 A0 / L3) ---------------------
@pytest.mark.parametrize("mp", [OGDEN, NEO], ids=["ogden", "neo_hookean"])
def test_textbook_closed_forms(mp):
    ds = designs(99, 20)
    m, spec = build(mp, ds)
    res = {s: run_cycle(m, spec, s) for s in ("constant_charge", "constant_voltage", "constant_field")}
    for i, d in enumerate(ds):
        c, l1, l2, phi = d["c"], d["lambda_min"], d["lambda_m"], d["phi_in"]
        C = lambda x: EPS * (c * x) ** 2 * A0 / L3  # noqa: E731
        Q = C(l2) * phi
        E = phi * c * l2 / L3  # the true field at c: D/(eps l1 l2) with D = eps (c l2)^2 phi / L3
        assert E == pytest.approx((EPS * (c * l2) ** 2 * phi / L3) / (EPS * l2 * c), rel=1e-14)
        want = {"constant_charge": Q**2 * (1 / C(l1) - 1 / C(l2)) / 2,
                "constant_voltage": phi**2 * (C(l2) - C(l1)) / 2,
                "constant_field": EPS * E**2 * V0 * np.log(l2 / l1)}
        for s, r in res.items():
            assert r.harvested_J[i] == pytest.approx(want[s], rel=1e-12), (s, d)


# --- 3. the envelope against brute-force quadrature ----------------------------------------------------
@pytest.mark.parametrize("name,mp,limits", CASES, ids=[f"{c[0]}-{'limits' if c[2] else 'plain'}" for c in CASES])
def test_envelope_matches_quadrature(name, mp, limits):
    model, p = mp
    ds = designs(555 + 3 * limits + (model == "neo_hookean"), 12, limits)
    m, spec = build(mp, ds)
    env = envelope_energy_J(m, spec)
    r = run_cycle(m, spec, "envelope")
    for i, d in enumerate(ds):
        want = envelope_reference(model, p, d)
        assert env[i] == pytest.approx(want, rel=1e-8), d
        assert r.harvested_J[i] == pytest.approx(want, rel=1e-8), d
        assert r.envelope_J[i] == pytest.approx(want, rel=1e-8), d


# --- 4. energy balance, per leg against my F -------------------------------------------------------------
@pytest.mark.parametrize("mp", [OGDEN, NEO], ids=["ogden", "neo_hookean"])
@pytest.mark.parametrize("limits", [False, True], ids=["plain", "limits"])
def test_energy_balance_and_state_function(mp, limits):
    model, p = mp
    ds = designs(777 + limits, 10, limits)
    ds = [d for d in ds if _inside(model, p, d)]
    m, spec = build(mp, ds)
    for shape in SHAPES:
        r = run_cycle(m, spec, shape)
        keys = [s.key for s in r.states]
        for i, d in enumerate(ds):
            c = d["c"]
            mech = [float(leg.mechanical_work_J[i]) for leg in r.legs]
            elec = [float(leg.electrical_work_J[i]) for leg in r.legs]
            scale = sum(abs(a) + abs(b) for a, b in zip(mech, elec))
            assert abs(sum(mech) + sum(elec)) <= 1e-9 * scale, (shape, d)
            for k in range(len(r.legs)):
                a, b = keys[k], keys[(k + 1) % len(keys)]
                dF = V0 * (F(model, p, r.stretch[b][i], c, r.displacement[b][i])
                           - F(model, p, r.stretch[a][i], c, r.displacement[a][i]))
                assert mech[k] + elec[k] == pytest.approx(dF, rel=1e-9, abs=1e-12 * scale), (shape, k, d)


# --- 5. zero-charge capacitance --------------------------------------------------------------------------
def test_zero_charge_capacitance():
    rng = np.random.default_rng(5)
    c = rng.uniform(1.0, 3.0, 8)
    l1 = rng.uniform(1.0, 5.0, 8)
    m = replace(make_membrane(n=8), loading=PureShear(c))
    C0 = EPS * A0 / L3
    np.testing.assert_allclose(m.capacitance(l1) / C0, (c * l1) ** 2, rtol=1e-14)
    eb = make_membrane()  # default equal-biaxial
    np.testing.assert_allclose(eb.capacitance(l1[:, None]).ravel() / C0, l1**4, rtol=1e-14)


# --- 6. stresses from deg = derivatives of my F ---------------------------------------------------------
@pytest.mark.parametrize("mp", [OGDEN, NEO, GENT, MOONEY], ids=["ogden", "neo_hookean", "gent", "mooney_rivlin"])
def test_stresses_are_derivatives_of_my_free_energy(mp):
    model, p = mp
    rng = np.random.default_rng(6)
    n = 12
    c = rng.uniform(1.0, 3.0, n)
    l1 = rng.uniform(1.0, 5.0, n)
    if model == "gent":  # stay inside the locking limit I1 - 3 < Jlim
        l1 = np.minimum(l1, 3.0)
    D = EPS * c * l1 * rng.uniform(0.0, 6e7, n)  # true fields up to 60 MV/m
    m = replace(make_membrane(model, p, n=n), loading=PureShear(c))
    got1, got2 = m.nominal_stress(l1, D), m.transverse_stress(l1, D)
    for i in range(n):
        a, b, q = l1[i], c[i], D[i]
        ds1 = d5(lambda x: F(model, p, x, b, q), a, 1e-4 * a)
        ds2 = d5(lambda y: F(model, p, a, y, q), b, 1e-4 * b)
        maxwell = q**2 / (EPS * a**2 * b**2)
        sc1 = abs(ds1 + q**2 / (EPS * a**3 * b**2)) + maxwell / a  # |W_1| + |Maxwell term|: cancellation-safe
        sc2 = abs(ds2 + q**2 / (EPS * a**2 * b**3)) + maxwell / b
        assert abs(got1[i] - ds1) <= 1e-8 * sc1, (model, a, b, q, got1[i], ds1)
        assert abs(got2[i] - ds2) <= 1e-8 * sc2, (model, a, b, q, got2[i], ds2)
        if model in ("ogden", "neo_hookean"):  # and my analytic derivatives
            assert got1[i] == pytest.approx(s1(model, p, a, b, q), rel=1e-12, abs=1e-12 * sc1)
            assert got2[i] == pytest.approx(W2(model, p, a, b) - q**2 / (EPS * a**2 * b**3), rel=1e-12,
                                            abs=1e-12 * sc2)
    # equal-biaxial: s = (1/2) dF/dlam along l2 = l1 = dF/dl1 at (lam, lam)
    eb = make_membrane(model, p, n=n)
    got = eb.nominal_stress(l1, D)
    for i in range(n):
        ds = d5(lambda x: F(model, p, x, l1[i], D[i]), l1[i], 1e-4 * l1[i])
        sc = abs(ds) + D[i] ** 2 / (EPS * l1[i] ** 5)
        assert abs(got[i] - ds) <= 1e-8 * sc, (model, l1[i], D[i], got[i], ds)


# --- 7. pull-in ----------------------------------------------------------------------------------------
def _phi_free(model, p, c, x):
    """Voltage of the free strip in equilibrium (s1 = 0): phi = L3 sqrt(W_1 x / (eps (x c)^2))."""
    return L3 * np.sqrt(W1(model, p, x, c) * x / (EPS * (x * c) ** 2))


@pytest.mark.parametrize("c", [1.0, 1.5, 2.0, 3.0])
def test_neo_hookean_pure_shear_never_pulls_in(c):
    m = replace(make_membrane(*NEO), loading=PureShear(np.array([c])))
    assert np.isnan(pull_in(m).stretch)
    # mine: phi^2 = L3^2 mu (1 - x^-4 c^-2) / (eps c^2) rises for every x > 1
    x = np.linspace(1.0001, 20.0, 5000)
    assert np.all(np.diff(_phi_free("neo_hookean", NEO[1], c, x)) > 0)


def test_neo_hookean_equibiaxial_pull_in():
    p = pull_in(make_membrane(*NEO))
    assert p.stretch == pytest.approx(2 ** (1 / 3), rel=1e-6)
    # phi = L3 sqrt(mu (lam - lam^-5) / (eps lam^3)) at its peak
    lam = 2 ** (1 / 3)
    assert p.voltage_V == pytest.approx(L3 * np.sqrt(2e4 * (lam - lam**-5) / (EPS * lam**3)), rel=1e-6)


def test_ogden_pure_shear_pull_in_c2():
    model, p = OGDEN
    c = 2.0
    m = replace(make_membrane(*OGDEN), loading=PureShear(np.array([c])))
    got = pull_in(m)
    # my own: scan phi(x), bracket the peak, brentq on d phi/dx (central differences)
    x = np.linspace(1.0001, 10.0, 4000)
    ph = _phi_free(model, p, c, x)
    k = int(np.argmax(ph))
    assert 0 < k < x.size - 1
    dphi = lambda t: d5(lambda y: _phi_free(model, p, c, y), t, 1e-5)  # noqa: E731
    peak = brentq(dphi, x[k - 1], x[k + 1], xtol=1e-14)
    # closed form: d/dx (x^(a-2) - x^(-a-2) c^-a) = 0 -> x^(2a) = (a+2) / ((2-a) c^a)
    a = p["alpha"][0]
    assert peak == pytest.approx(((a + 2) / ((2 - a) * c**a)) ** (1 / (2 * a)), rel=1e-9)
    assert 1.40 < peak < 1.42
    assert got.stretch == pytest.approx(peak, rel=1e-6)
    assert got.voltage_V == pytest.approx(_phi_free(model, p, c, peak), rel=1e-6)
