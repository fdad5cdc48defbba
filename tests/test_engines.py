"""The two engines of cycles in time: the compiled kernels (numba) agree with the numpy reference."""

from __future__ import annotations

import os
import subprocess
import sys
import zlib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import degcli as deg
from degcli.core import engines, stepping
from degcli.core.cycles import rate_shapes
from degcli.core.kinematics import PureShear, Uniaxial
from degcli.core.rate import Ramp, branches_of, cycle_map, cycle_ramps, periodic_steady_state
from degcli.core.viscoelastic import Branches, Leakage

pytest.importorskip("numba")

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "configs" / "vhb4910_viscoelastic.toml"
RTOL = 1e-10


def _close(a, b, what, scale=None, rtol=RTOL):
    """Equal to rtol of the quantity's scale (its largest magnitude over the batch, or ``scale`` for a
    residual: what it is the residual of), exactly where not finite."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, what
    if a.dtype.kind not in "fc":
        assert np.array_equal(a, b), what
        return
    finite = np.isfinite(a)
    assert np.array_equal(finite, np.isfinite(b)) and np.array_equal(a[~finite], b[~finite], equal_nan=True), what
    scale = np.max(np.abs(a[finite]), initial=0.0) if scale is None else scale
    assert np.all(np.abs(a[finite] - b[finite]) <= rtol * scale + 1e-300), (what, np.max(np.abs(a - b)), scale)


def _random_batch(mode, n, seed):
    """Random designs in time of the example film: frequency, stretches, voltage, leakage on some, force
    control on some; pure shear with a random transverse stretch."""
    rng = np.random.default_rng(seed)
    membrane, spec = deg.load(EXAMPLE).batch(n)
    if mode == "pure_shear":
        membrane = replace(membrane, loading=PureShear(rng.uniform(1.0, 3.0, n)))
    elif mode == "uniaxial":
        membrane = replace(membrane, loading=Uniaxial())
    leaking = rng.random(n) < 0.5
    lk = membrane.leakage
    membrane = replace(membrane, leakage=Leakage(np.where(leaking, lk.sigma_0_S_per_m, 0.0) * np.ones(n),
                                                 lk.field_scale_V_per_m * np.ones(n)))
    spec = replace(spec, frequency_Hz=rng.uniform(0.1, 5.0, n), lambda_m=rng.uniform(3.0, 5.0, n),
                   lambda_min=rng.uniform(1.3, 2.2, n), phi_in_V=rng.uniform(500.0, 4000.0, n),
                   force_control=rng.random(n) < 0.3)
    return membrane, spec


def _outputs(r):
    """Every number a cycle in time reports: its columns, legs, sampled series and steady state."""
    out = {f"col {k}": v for k, v in r.summary_columns().items()}
    for i, leg in enumerate(r.legs):
        out[f"leg {i} mechanical"], out[f"leg {i} electrical"] = leg.mechanical_work_J, leg.electrical_work_J
        lam, D = leg.path(9, None)
        out[f"leg {i} path lam"], out[f"leg {i} path D"] = lam, D
    for i, s in enumerate(r.series):
        for name in ("t", "lam", "D", "branch_stress", "transverse_branch_stress", "e_end"):
            out[f"series {i} {name}"] = getattr(s, name)
    for key in ("start_log_xi", "steady_change", "cycles_to_steady", "viscous_J", "leakage_J", "stored_change_J"):
        out[key] = getattr(r, key)
    return out


def _by_both_engines(shape, membrane, spec):
    """The shape's cycle in time by each engine (40 steps a leg), and every output of each; with the residuals'
    scales (what they are residuals of: ln xi, about 1; the energy dissipated)."""
    cls = rate_shapes()[shape]
    runs = {}
    for name in engines.ENGINES:
        with engines.using(name):
            runs[name] = cls.run(membrane, spec, steps=40)
    a, b = (_outputs(runs[name]) for name in engines.ENGINES)
    assert a.keys() == b.keys()
    return runs, a, b, {"steady_change": 1.0, "stored_change_J": np.max(a["viscous_J"])}


@pytest.mark.parametrize("mode", ["equibiaxial", "pure_shear"])
@pytest.mark.parametrize("shape", sorted(rate_shapes()))
def test_the_engines_agree_on_every_output(shape, mode):
    membrane, spec = _random_batch(mode, 5, seed=zlib.crc32(f"{shape} {mode}".encode()))
    runs, a, b, residual = _by_both_engines(shape, membrane, spec)  # (agreeing to rounding)
    stress_scale = np.max(np.abs(membrane.loading.stress(membrane.material, spec.lambda_m)))
    residual.update({k: stress_scale for k in a if k.endswith("margin_Pa")})  # a margin: on the stress's scale
    for key in a:
        _close(a[key], b[key], key, residual.get(key))
    assert np.all(np.abs(runs["compiled"].balance_residual) < 1e-6)


@pytest.mark.parametrize("shape", ["constant_charge", "seed"])
def test_the_engines_agree_on_a_free_width(shape):
    """Uniaxial: each engine traces the strip's width to s2 = 1e-10 of the shear modulus on its own (the traces'
    sweeps amplify the engines' last-bit differences up to that), so they agree to that, not to rounding."""
    membrane, spec = _random_batch("uniaxial", 3, seed=zlib.crc32(f"{shape} uniaxial".encode()))
    spec = replace(spec, lambda_min=np.full(3, 2.5), lambda_m=np.array([3.5, 4.0, 4.5]))  # (taut throughout)
    runs, a, b, residual = _by_both_engines(shape, membrane, spec)
    residual.update({k: 1e7 for k in ("cycles_to_steady", "col cycles_to_steady_state")})  # a count: to one cycle
    for key in a:
        _close(a[key], b[key], key, residual.get(key), rtol=1e-7)
    for r in runs.values():
        assert np.all(r.width_residual <= 1e-10) and np.all(np.abs(r.balance_residual) < 1e-8)


@pytest.mark.parametrize("paired", [False, True])
def test_a_leg_stepped_by_either_engine_is_the_same(paired):
    """Every stage value of the stretches and of the leaking charge, the step ends and the sensitivity,
    for linear and half-cosine ramps, one step of zero length among them."""
    rng = np.random.default_rng(7)
    n, N = 6, 3
    G, tau = rng.uniform(1e3, 3e4, (n, N)), np.geomspace(0.01, 50.0, N) * rng.uniform(0.5, 2.0, (n, 1))
    membrane, _ = deg.load(EXAMPLE).batch(n)
    if paired:
        membrane = replace(membrane, loading=PureShear(rng.uniform(1.0, 3.0, n)))
    membrane = replace(membrane, branches=Branches(G, tau))
    branches = branches_of(membrane, n)
    ramp = Ramp(np.zeros(n), rng.uniform(0.1, 2.0, n), rng.uniform(1.2, 2.0, n), rng.uniform(3.0, 5.0, n),
                rng.random(n) < 0.5)
    e0 = branches.relaxed(ramp.lam_from) + rng.normal(0.0, 0.1, (n, branches.relaxed(ramp.lam_from).shape[1]))
    dt = ramp.duration_s / 30
    dt[2] = 0.0
    leakage = Leakage(np.full(n, 3e-14), np.full(n, 40e6))
    eps = membrane.permittivity_F_per_m * np.ones(n)
    D0 = rng.uniform(1e-4, 4e-3, n)
    legs = {}
    for name in engines.ENGINES:
        with engines.using(name):
            legs[name] = stepping.step_leg(branches, ramp, ramp.start_s, dt, 30, e0, leakage, D0, eps,
                                           membrane.loading, sensitivity=True)
    a, b = legs["numpy"], legs["compiled"]
    for field in ("e", "D", "e_ends", "D_ends", "sensitivity"):
        if getattr(a, field) is None:
            assert getattr(b, field) is None and (field == "sensitivity" and paired)
            continue
        _close(getattr(a, field), getattr(b, field), field)
    assert np.array_equal(a.e_ends[-1, 2], e0[2])  # no time, no flow


def _steady_by_both(mode, n, seed, **options):
    """The periodic steady state of a random batch by each engine (40 steps a leg), and the batch's branches and ramps."""
    membrane, spec = _random_batch(mode, n, seed=seed)
    branches, ramps = branches_of(membrane, n), cycle_ramps(spec.broadcast(n), n)
    found = {}
    for name in engines.ENGINES:
        with engines.using(name):
            found[name] = periodic_steady_state(branches, ramps, branches.relaxed(spec.lambda_min), 40, **options)
    return found, branches, ramps


def test_the_steady_state_is_the_same_by_either_engine():
    found, branches, ramps = _steady_by_both("pure_shear", 3, 3)
    for name in engines.ENGINES:
        with engines.using(name):
            again, _ = cycle_map(branches, ramps, found[name].e, 40)
            assert np.max(np.abs(again - found[name].e)) < 1e-10
    _close(found["numpy"].e, found["compiled"].e, "e")
    # paired branches: the map's derivative is a forward difference (step 1e-7) of a map each engine computes to
    # its stages' Newton tolerance (1e-14 a stage, about 1e-13 over a cycle), so the two agree to about 2e-13 / 1e-7
    # (6.5e-7 on one machine, below 1e-6 on another)
    assert np.allclose(found["numpy"].contraction, found["compiled"].contraction, rtol=1e-5, atol=0)


@pytest.mark.parametrize("newton_iterations, repetitions", [(20, 200), (1, 200), (0, 3)])
def test_the_compiled_steady_state_takes_the_numpy_engines_steps(newton_iterations, repetitions):
    """Equal-biaxial branches: the compiled engine's steady state in one call (compiled.steady_state) is the numpy
    engine's, iteration for iteration: Newton's method, then repetition where Newton's is cut short, then
    neither found (three repetitions from the relaxed film)."""
    found, _, _ = _steady_by_both("equibiaxial", 7, 21, newton_iterations=newton_iterations, repetitions=repetitions,
                                  guess=repetitions > 3)
    a, b = found["numpy"], found["compiled"]
    assert (a.iterations, a.method) == (b.iterations, b.method)
    np.testing.assert_array_equal(a.found, b.found)
    assert a.found.all() == (repetitions > 3)
    for field in ("e", "change", "contraction"):
        _close(getattr(a, field), getattr(b, field), field, 1.0)


def test_the_engine_is_chosen_by_using_then_the_environment(monkeypatch):
    monkeypatch.delenv("DEG_ENGINE", raising=False)
    assert engines.engine() == "compiled"
    monkeypatch.setenv("DEG_ENGINE", " NumPy ")
    assert engines.engine() == "numpy"
    with engines.using("compiled"):
        assert engines.engine() == "compiled"
    monkeypatch.setenv("DEG_ENGINE", "fast")
    with pytest.raises(ValueError, match="DEG_ENGINE: unknown engine 'fast'; choose one of: numpy, compiled"):
        engines.engine()
    with pytest.raises(ValueError, match="unknown engine 'gpu'"):
        with engines.using("gpu"):
            pass
    monkeypatch.setattr(engines, "compiled_available", lambda: False)
    monkeypatch.delenv("DEG_ENGINE")
    assert engines.engine() == "numpy"  # the fallback where numba is absent
    monkeypatch.setenv("DEG_ENGINE", "compiled")
    with pytest.raises(ValueError, match=r"needs numba \(pip install 'deg\[compiled\]'\)"):
        engines.engine()


@pytest.mark.parametrize("value, message", [
    ("fast", "deg: error: DEG_ENGINE: unknown engine 'fast'; choose one of: numpy, compiled"),
    ("numpy", None),
])
def test_deg_engine_from_the_command_line(value, message):
    proc = subprocess.run([sys.executable, "-m", "degcli", "cycle", "run", "--no-plot", "--json"],
                          capture_output=True, text=True, env={**os.environ, "DEG_ENGINE": value})
    if message is None:
        assert proc.returncode == 0 and proc.stderr == ""
    else:
        assert proc.returncode == 1 and proc.stderr.strip() == message and proc.stdout == ""


def test_unphysical_inputs_are_nan_by_either_engine_never_an_exception():
    """A relaxation time of zero or a stretch of nan gives nan where numpy does (the command line reports
    such a design as infeasible); the compiled kernels divide as numpy does, without raising."""
    n = 3
    membrane, _ = deg.load(EXAMPLE).batch(n)
    membrane = replace(membrane, branches=Branches(np.full((n, 2), 1e4), np.array([[0.0, 1.0], [1.0, 1.0], [1.0, 1.0]])))
    branches = branches_of(membrane, n)
    ramp = Ramp(np.zeros(n), np.ones(n), np.array([1.5, np.nan, 1.5]), np.full(n, 3.0), np.zeros(n, bool))
    e0 = branches.relaxed(np.full(n, 1.5))
    legs = {}
    for name in engines.ENGINES:
        with engines.using(name), np.errstate(all="ignore"):
            legs[name] = stepping.step_leg(branches, ramp, ramp.start_s, np.full(n, 0.1), 5, e0, sensitivity=True)
    for field in ("e", "e_ends", "sensitivity"):
        _close(getattr(legs["numpy"], field), getattr(legs["compiled"], field), field)
    assert np.isnan(legs["compiled"].e_ends[-1, 0, 0]) and np.isnan(legs["compiled"].e_ends[-1, 1]).all()
    assert np.isfinite(legs["compiled"].e_ends[-1, 2]).all()


@pytest.mark.parametrize("engine, compiled_ran", [("numpy", "False"), ("", "True")])
def test_the_numpy_engine_runs_in_time_without_numba(engine, compiled_ran):
    """The fallback needs no compiler: with DEG_ENGINE=numpy a cycle in time never imports numba nor loads the
    compiled kernels (as where the extra is absent); unchosen, numba is installed here, and the compiled engine
    runs (on the kernels built ahead of time, which need no numba: test_prebuilt)."""
    code = ("import sys; from typer.testing import CliRunner; from degcli.cli.main import app; "
            "from degcli.core import prebuilt; "
            f"r = CliRunner().invoke(app, ['cycle', 'run', {str(EXAMPLE)!r}, '--no-plot', '--json']); "
            "assert r.exit_code == 0, r.output; print('numba' in sys.modules, prebuilt._loaded is not None)")
    env = {**{k: v for k, v in os.environ.items() if k != "DEG_ENGINE"}, **({"DEG_ENGINE": engine} if engine else {})}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    numba_imported, ran = proc.stdout.split()
    assert ran == compiled_ran and (numba_imported == "False" or compiled_ran == "True")


def test_the_engine_benchmark_runs_small(capsys, monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "scripts"))
    import bench_engine

    assert bench_engine.main(["--sweep", "4", "--repeat", "1", "--skip-optimize", "--skip-process"]) == 0
    out = capsys.readouterr().out
    one = next(x for x in out.splitlines() if x.startswith("bench_engine_one:"))
    sweep = next(x for x in out.splitlines() if x.startswith("bench_engine_sweep:"))
    assert float(one.split("ratio=")[1]) > 1.0 and "designs=4" in sweep


def test_a_block_choosing_the_engine_is_its_threads_own():
    """Two threads in blocks of their own, the first leaving while the second is inside: each sees its own
    choice throughout, and none is left behind."""
    import threading

    seen, a_in, b_in, a_out = {}, threading.Event(), threading.Event(), threading.Event()

    def first():
        with engines.using("numpy"):
            a_in.set()
            b_in.wait()
            seen["first inside"] = engines.engine()
        a_out.set()

    def second():
        a_in.wait()
        seen["second before"] = engines.engine()
        with engines.using("compiled"):
            b_in.set()
            a_out.wait()
            seen["second inside, the first gone"] = engines.engine()

    threads = [threading.Thread(target=first), threading.Thread(target=second)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    default = engines.engine()
    assert seen == {"first inside": "numpy", "second before": default, "second inside, the first gone": "compiled"}


@pytest.mark.parametrize("mode", ["equibiaxial", "pure_shear"])
def test_the_engines_agree_where_the_edge_turns_corners_near_its_limits(mode):
    """Designs near their limits (a tension floor, a breakdown safety, an output voltage, stretch fractions
    away from a half) make the edge turn corners where the charge held ties with a curve: each corner step
    is split between the very times its modes are read at, so the engines still agree (an ulp of time once
    moved such a tie and cost 3e-5 of the harvest) and the leg energies converge with the steps."""
    n = 24
    rng = np.random.default_rng(1000 + zlib.crc32(("pslim" if mode == "pure_shear" else "eblim").encode()) % 997)
    membrane, spec = deg.load(EXAMPLE).batch(n)
    if mode == "pure_shear":
        membrane = replace(membrane, loading=PureShear(rng.uniform(1.0, 3.0, n)))
    elif mode == "uniaxial":
        membrane = replace(membrane, loading=Uniaxial())
    lk = membrane.leakage
    leaking = rng.random(n) < 0.5
    sigma_0 = np.where(leaking, lk.sigma_0_S_per_m * rng.choice([1, 30, 1000], n), 0.0)
    membrane = replace(membrane, leakage=Leakage(sigma_0 * np.ones(n), lk.field_scale_V_per_m * np.ones(n)))
    spec = replace(spec, frequency_Hz=rng.choice([0.05, 0.3, 1.0, 3.0, 10.0], n) * rng.uniform(0.8, 1.2, n),
                   lambda_m=rng.uniform(2.6, 5.5, n), lambda_min=rng.uniform(1.1, 2.6, n),
                   phi_in_V=np.exp(rng.uniform(np.log(300), np.log(12000), n)), force_control=rng.random(n) < 0.4,
                   min_stress_Pa=rng.choice([0.0, 2e3, 1e4], n),
                   phi_out_V=np.where(rng.random(n) < 0.5, rng.uniform(3e3, 2e4, n), np.nan),
                   breakdown_safety=rng.choice([1.0, 1.5, 3.0], n), cosine_profile=rng.random(n) < 0.5,
                   stretch_fraction=rng.uniform(0.2, 0.8, n))
    runs = {}
    for name in engines.ENGINES:
        with engines.using(name), np.errstate(all="ignore"):
            runs[name] = rate_shapes()["seed"].run(membrane, spec)
    a, b = runs["numpy"], runs["compiled"]
    np.testing.assert_allclose(a.harvested_J, b.harvested_J, rtol=1e-9, atol=1e-12 * np.max(np.abs(a.harvested_J)))
    for la, lb in zip(a.legs, b.legs):
        scale = np.max(np.abs(la.mechanical_work_J))
        assert np.max(np.abs(la.mechanical_work_J - lb.mechanical_work_J)) <= 1e-9 * scale


def test_vexp_is_numpys_exp_to_an_ulp_from_underflow_to_overflow():
    from numba import njit

    from degcli.core import compiled

    many = njit(lambda xs: np.array([compiled.vexp(x) for x in xs]))
    xs = np.concatenate([np.linspace(-746.0, -700.0, 20001), np.linspace(700.0, 710.0, 20001),
                         np.random.default_rng(5).uniform(-60.0, 60.0, 20000), [np.inf, -np.inf, np.nan, 0.0]])
    with np.errstate(over="ignore"):
        ref = np.exp(xs)
    got = many(xs)
    assert np.array_equal(np.isnan(got), np.isnan(ref)) and np.array_equal(np.isinf(got), np.isinf(ref))
    assert np.array_equal(got == 0.0, ref == 0.0)
    fine = np.isfinite(ref) & (ref > 0)
    assert np.max(np.abs(got[fine] - ref[fine]) / np.spacing(ref[fine])) <= 1.0


def test_a_batch_on_threads_runs_on_the_engine_its_caller_chose(monkeypatch):
    """The chunks of a batch run on a thread pool; each runs in its caller's context, so a block choosing the
    numpy engine holds for them too."""
    from degcli.core import batch

    def refuse(*args, **kwargs):
        raise AssertionError("the compiled engine ran inside using('numpy')")

    monkeypatch.setattr(stepping, "_step_compiled", refuse)
    membrane, spec = _random_batch("equibiaxial", 2, seed=1)
    with engines.using("numpy"):
        cols = batch.summarise_cycles(membrane, spec, "seed", chunk=1, workers=2)
    assert cols["energy_J.harvested"].shape == (2,)


def test_the_stage_values_need_the_stages():
    membrane, _ = deg.load(EXAMPLE).batch(1)
    branches = branches_of(membrane, 1)
    ramp = Ramp(np.zeros(1), np.ones(1), np.full(1, 1.5), np.full(1, 3.0), np.zeros(1, bool))
    for name in engines.ENGINES:
        with engines.using(name), pytest.raises(ValueError, match="need the stages"):
            stepping.step_leg(branches, ramp, ramp.start_s, np.full(1, 0.1), 2, branches.relaxed(ramp.lam_from),
                              stages=False, values=True)


# --- the compiled engine's roots inside a step ---------------------------------------------------------


def _film(mode, n, rng):
    membrane, spec = deg.load(EXAMPLE).batch(n)
    if mode == "pure_shear":
        membrane = replace(membrane, loading=PureShear(rng.uniform(1.0, 3.0, n)))
    return membrane, spec


@pytest.mark.parametrize("mode", ["equibiaxial", "pure_shear"])
def test_the_limit_curves_are_linear_in_the_branches_stresses_as_their_slopes_say(mode):
    """curves_sq with offsets s1, s2 is c0 + d1 s1 + d2 s2 (limits.curves_sq_offset_slopes), which the compiled
    root searches read; a free width's curves are roots, and have no slopes."""
    from degcli.core import limits

    rng = np.random.default_rng(11)
    n = 40
    membrane, spec = _film(mode, n, rng)
    bounds = replace(spec.broadcast(n).bounds, min_stress_Pa=rng.choice([0.0, 5e3], n),
                     output_voltage_V=np.where(rng.random(n) < 0.5, 8e3, np.nan))
    lam = rng.uniform(1.2, 5.0, (3, n))
    s1, s2 = rng.uniform(-2e4, 2e4, (2, 3, n))
    rows = limits.OPEN_CIRCUIT_EVENTS
    c0 = limits.curves_sq(membrane, bounds, lam, rows=rows)
    d1, d2 = limits.curves_sq_offset_slopes(membrane, lam, rows)
    with np.errstate(invalid="ignore"):
        linear = c0 + d1 * s1 + d2 * s2
    exact = limits.curves_sq(membrane, bounds, lam, rows=rows, tension_offset_Pa=s1, transverse_offset_Pa=s2)
    assert np.array_equal(np.isinf(exact), np.isinf(linear))
    fine = np.isfinite(exact)
    assert np.all(np.abs(linear[fine] - exact[fine]) <= 1e-13 * np.max(np.abs(c0[np.isfinite(c0)])))
    assert limits.curves_sq_offset_slopes(replace(membrane, loading=Uniaxial()), lam, rows) is None


@pytest.mark.parametrize("mode", ["equibiaxial", "pure_shear"])
def test_a_steps_series_hold_its_stretch_and_limit_curves_to_rounding(mode):
    """rate.step_series: the stretch, ln lambda1 and ln lambda2, the areal stretch and every limit curve's parts
    along a step of the relaxation, at points between the series' nodes; the curves that do not count are absent."""
    from degcli.core import compiled, limits
    from degcli.core.rate import EDGE_CURVES, step_series

    rng = np.random.default_rng(12)
    n = 8
    membrane, spec = _film(mode, n, rng)
    spec = replace(spec, force_control=rng.random(n) < 0.5).broadcast(n)
    branches, (_, down) = branches_of(membrane, n), cycle_ramps(spec, n)
    dt = down.duration_s / 40
    t = down.start_s + rng.integers(0, 40, n) * dt
    force = np.asarray(spec.force_control)
    series = step_series(membrane, branches, spec.bounds, down, t, dt, EDGE_CURVES, force)
    assert series.ok.all()
    from numba import njit

    at = njit(lambda coef, u: compiled._series(coef, u))
    u = rng.uniform(0.0, 1.0, n)
    lam = down.at(t + u * dt)[0]
    c0 = limits.curves_sq(membrane, spec.bounds, lam, force, rows=EDGE_CURVES)
    d1, d2 = limits.curves_sq_offset_slopes(membrane, lam, EDGE_CURVES)
    logs = branches.drive_logs(lam) if branches.paired else (np.log(lam), None)
    for j in range(n):
        def value(coef):
            return at(np.ascontiguousarray(coef[..., j]), u[j])

        assert value(series.lam) == pytest.approx(lam[j], rel=1e-14)
        assert value(series.log1) == pytest.approx(logs[0][j], abs=1e-14)
        if branches.paired:
            assert value(series.log2) == pytest.approx(logs[1][j], abs=1e-14)
        assert value(series.areal) == pytest.approx(membrane.loading.areal_stretch(lam)[j], rel=1e-14)
        for r in range(EDGE_CURVES):
            if series.absent[r, j]:
                assert c0[r, j] == np.inf
                continue
            scale = abs(c0[r, j])
            assert abs(value(series.c0[r]) - c0[r, j]) <= 1e-13 * scale
            assert abs(value(series.c1[r]) - d1[r, j]) <= 1e-13 * abs(d1[r, j]) + 1e-300
            assert abs(value(series.c2[r]) - d2[r, j]) <= 1e-13 * abs(d2[r, j]) + 1e-300


@pytest.mark.parametrize("mode", ["equibiaxial", "pure_shear"])
def test_the_compiled_root_searches_agree_with_the_numpy_way_and_fall_back_to_it(mode, monkeypatch):
    """The compiled engine finds an open circuit's event and the edge's corners from the ramp's series, or where those
    do not converge from the steps' series; where a step's series has not converged (here: none, SERIES_TAIL below zero) it searches the numpy way. Either way the cycle
    is the numpy engine's, on random designs near their limits, with leakage and force control."""
    from degcli.core import rate

    n = 12
    rng = np.random.default_rng(99 if mode == "pure_shear" else 98)
    membrane, spec = _random_batch(mode, n, seed=int(rng.integers(1 << 30)))
    spec = replace(spec, min_stress_Pa=rng.choice([0.0, 2e3], n), breakdown_safety=rng.choice([1.0, 2.0], n),
                   phi_out_V=np.where(rng.random(n) < 0.5, rng.uniform(3e3, 2e4, n), np.nan))
    runs, searched = {}, []
    found, split, ended = rate.roots_in_steps, rate.split_steps_compiled, rate.open_circuit_end_compiled
    monkeypatch.setattr(rate, "roots_in_steps", lambda *a, **k: searched.append((name, "slack")) or found(*a, **k))
    monkeypatch.setattr(rate, "open_circuit_end_compiled",
                        lambda *a, **k: searched.append((name, "slack")) or ended(*a, **k))
    monkeypatch.setattr(rate, "split_steps_compiled",
                        lambda *a, **k: searched.append((name, "leave")) or split(*a, **k))
    nodes = rate.RAMP_SERIES_NODES
    for name, tail, ramp_nodes in (("numpy", rate.SERIES_TAIL, nodes), ("compiled", rate.SERIES_TAIL, nodes),
                                   ("steps", rate.SERIES_TAIL, (4,)), ("fallback", -1.0, nodes)):
        monkeypatch.setattr(rate, "SERIES_TAIL", tail)
        monkeypatch.setattr(rate, "RAMP_SERIES_NODES", ramp_nodes)  # (4: the ramp's do not converge, the steps' do)
        with engines.using("numpy" if name == "numpy" else "compiled"), np.errstate(all="ignore"):
            runs[name] = rate_shapes()["seed"].run(membrane, spec, steps=40)
    assert {("compiled", "slack"), ("compiled", "leave"), ("steps", "slack"), ("steps", "leave")} <= set(searched)
    assert {name for name, _ in searched} == {"compiled", "steps"}
    a = _outputs(runs["numpy"])
    residual = {"steady_change": 1.0, "stored_change_J": np.max(a["viscous_J"])}
    stress_scale = np.max(np.abs(membrane.loading.stress(membrane.material, spec.lambda_m)))
    residual.update({k: stress_scale for k in a if k.endswith("margin_Pa")})
    for name in ("compiled", "steps", "fallback"):
        b = _outputs(runs[name])
        for key in a:
            _close(a[key], b[key], f"{name}: {key}", residual.get(key))


@pytest.mark.parametrize("mode", ["equibiaxial", "pure_shear"])
def test_an_open_circuits_end_from_its_ramps_series_is_the_numpy_engines(mode):
    """The compiled engine's end of an open circuit in one call (the ramp's series, rate.RAMP_SERIES_NODES): the same
    event and started_outside as the numpy engine's march and root search, the same time to 1e-12 of the ramp, on
    random designs and charges, with leakage, the charge beyond a limit at the start on some, below every limit
    throughout on others."""
    from degcli.core import rate

    n = 16
    rng = np.random.default_rng(41 if mode == "pure_shear" else 40)
    membrane, spec = _random_batch(mode, n, seed=int(rng.integers(1 << 30)))
    spec = replace(spec, phi_out_V=np.where(rng.random(n) < 0.5, rng.uniform(3e3, 2e4, n), np.nan)).broadcast(n)
    branches, (_, down) = branches_of(membrane, n), cycle_ramps(spec, n)
    e0 = branches.relaxed(spec.lambda_m) - rng.uniform(0.0, 0.3, (n, branches.count * (2 if branches.paired else 1)))
    lowest = np.sqrt(np.min(rate.curves_sq(membrane, spec.bounds, spec.lambda_m * np.ones(n), 0.0), axis=0))
    D0 = lowest * rng.choice([0.0, 0.3, 0.9, 0.99, 5.0], n)
    series = rate.ramp_series(membrane, branches, spec.bounds, down, rate.limits.OPEN_CIRCUIT_EVENTS)
    assert series.ok.all()
    ends = {}
    for name in engines.ENGINES:
        with engines.using(name):
            ends[name] = rate.find_open_circuit_end(membrane, branches, rate.leakage_of(membrane, n), spec.bounds,
                                                    down, e0, D0, 20)
    a, b = ends["numpy"], ends["compiled"]
    assert a.started_outside.any() and (a.event >= 0).any() and (a.event < 0).any()
    np.testing.assert_array_equal(a.started_outside, b.started_outside)
    np.testing.assert_array_equal(a.event, b.event)
    assert np.max(np.abs(a.t - b.t)) <= 1e-12 * np.max(down.duration_s)


@pytest.mark.parametrize("mode", ["equibiaxial", "pure_shear"])
def test_designs_over_wide_ranges_read_their_ramps_series_of_more_nodes(mode, monkeypatch):
    """Designs of the example's film over wide ranges (stretches, frequency, stretch fraction, profile): the ramp's
    series of 32 nodes do not converge for every one, those of 64 do (rate.RAMP_SERIES_NODES), and the compiled engine
    reads them: its cycles are the numpy engine's."""
    from degcli.core import rate

    n = 10
    rng = np.random.default_rng(17 if mode == "pure_shear" else 16)
    membrane, spec = _random_batch(mode, n, seed=int(rng.integers(1 << 30)))
    lam_m = rng.uniform(2.0, 9.0, n)
    spec = replace(spec, lambda_m=lam_m, lambda_min=np.minimum(rng.uniform(1.05, 3.0, n), lam_m - 0.1),
                   frequency_Hz=np.exp(rng.uniform(np.log(0.01), np.log(50.0), n)),
                   stretch_fraction=rng.choice([0.02, 0.2, 0.5, 0.8, 0.98], n), cosine_profile=rng.random(n) < 0.5)
    branches, (_, down) = branches_of(membrane, n), cycle_ramps(spec.broadcast(n), n)
    nodes = [rate.ramp_series(membrane, branches, spec.bounds, down, rate.EDGE_CURVES, quadratures=True).lam.shape[0]]
    assert nodes == [rate.RAMP_SERIES_NODES[-1]]
    ended = []
    found = rate.open_circuit_end_compiled
    monkeypatch.setattr(rate, "open_circuit_end_compiled", lambda *a, **k: ended.append(1) or found(*a, **k))
    runs = {}
    for name in engines.ENGINES:
        with engines.using(name), np.errstate(all="ignore"):
            runs[name] = _outputs(rate_shapes()["seed"].run(membrane, spec, steps=40))
    assert ended
    residual = {"steady_change": 1.0, "stored_change_J": np.max(runs["numpy"]["viscous_J"])}
    stress_scale = np.max(np.abs(membrane.loading.stress(membrane.material, spec.lambda_m)))
    residual.update({k: stress_scale for k in runs["numpy"] if k.endswith("margin_Pa")})
    for key in runs["numpy"]:
        _close(runs["numpy"][key], runs["compiled"][key], key, residual.get(key))


def test_the_open_circuit_and_the_edge_after_it_read_one_series_of_their_ramp(monkeypatch):
    """rate.RampSeries: a cycle's open circuit and its edge read the same series of the relaxation (found once, for
    the walk's film and bounds), and the cycle is the one each finds its own from."""
    from degcli.core import rate

    made = []
    series = rate.ramp_series
    monkeypatch.setattr(rate, "ramp_series", lambda *a, **k: made.append(a[4]) or series(*a, **k))
    membrane, spec = deg.load(EXAMPLE).batch(3)
    with engines.using("compiled"):
        shared = _outputs(rate_shapes()["seed"].run(membrane, spec, steps=40))
        assert made == [rate.EDGE_CURVES]
        monkeypatch.setattr(rate.RampSeries, "of", lambda *a: None)  # (each leg its own)
        apart = _outputs(rate_shapes()["seed"].run(membrane, spec, steps=40))
    assert len(made) == 3
    for key in shared:
        a, b = np.asarray(shared[key]), np.asarray(apart[key])
        if a.dtype.kind == "f":
            np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13 * np.max(np.abs(a), initial=0.0), err_msg=key)
        else:
            np.testing.assert_array_equal(a, b, err_msg=key)


def test_the_series_coefficients_are_each_designs_own_in_any_batch():
    """stepping.series_coefficients (the compiled contraction rate.step_series uses): numpy's product to rounding,
    and a design's coefficients bit for bit the same alone and in a batch of any width."""
    from degcli.core.rate import chebyshev_nodes
    from degcli.core.stepping import series_coefficients

    rng = np.random.default_rng(3)
    _, T = chebyshev_nodes(32)
    values = rng.normal(size=(5, 32, 37)) * 10.0 ** rng.integers(-20, 20, (5, 1, 37))
    coef = series_coefficients(T, values)
    exact = np.einsum("km,qmj->qkj", T, values)
    assert np.all(np.abs(coef - exact) <= 1e-14 * np.max(np.abs(values), axis=1, keepdims=True))
    for j in (0, 7, 36):
        np.testing.assert_array_equal(series_coefficients(T, values[:, :, j:j + 1])[:, :, 0], coef[:, :, j])
    np.testing.assert_array_equal(series_coefficients(T, values[:, :, 3:9]), coef[:, :, 3:9])


def test_the_series_are_read_where_they_converge_and_the_rest_searched_the_numpy_way(monkeypatch):
    """A batch whose steps' series converge for some designs only: those are found in the compiled call, the
    rest by core.roots, and the open circuit ends where the numpy engine ends it."""
    from degcli.core import rate

    n = 6
    membrane, spec = _random_batch("equibiaxial", n, seed=5)
    spec = spec.broadcast(n)
    made = rate.step_series

    def half(*args, **kwargs):
        s = made(*args, **kwargs)
        return None if s is None else replace(s, ok=s.ok & (np.arange(s.ok.size) % 2 == 0))

    monkeypatch.setattr(rate, "step_series", half)
    branches, (_, down) = branches_of(membrane, n), cycle_ramps(spec, n)
    e0 = branches.relaxed(spec.lambda_m)
    D0 = 0.9 * np.sqrt(np.min(rate.curves_sq(membrane, spec.bounds, spec.lambda_m * np.ones(n), 0.0), axis=0))
    ends = {}
    for name in engines.ENGINES:
        with engines.using(name):
            ends[name] = rate.find_open_circuit_end(membrane, branches, rate.leakage_of(membrane, n), spec.bounds,
                                                    down, e0, D0, 20)
    assert np.all(ends["numpy"].event >= 0)
    np.testing.assert_array_equal(ends["numpy"].event, ends["compiled"].event)
    assert np.max(np.abs(ends["numpy"].t - ends["compiled"].t)) <= 1e-12 * np.max(down.duration_s)


def test_a_corner_whose_levels_tie_by_rounding_makes_no_second_corner():
    """After a corner of the edge the level it left and the one it met are equal, up to rounding (1e-19 of 1e-5):
    the level left does not take over again unless it falls rate.TIE_RTOL below (before, the sign of that rounding
    decided, a bracket without a sign change sent the root search to a false corner, and 40 steps were 8e-4 off the
    harvest; the engines, rounding differently, disagreed by as much). A Gent film near its lock under force control."""
    from degcli.core.materials import Hyperelastic

    m, s = deg.load(EXAMPLE).batch(1)
    m = replace(m, material=Hyperelastic("gent", {"mu": np.full(1, 25e3), "Jlim": np.full(1, 39.82223341111559)}))
    s = replace(s, lambda_m=np.array([4.42297417]), phi_in_V=np.array([2704.69113582]),
                lambda_min=np.array([1.52755911]), phi_out_V=np.array([13079.99730777]),
                breakdown_safety=np.array([2.0]), force_control=np.array([True]), frequency_Hz=np.array([1.47400291]),
                stretch_fraction=np.array([0.7890268]))
    power = {}
    for steps in (40, 160):
        for name in engines.ENGINES:
            with engines.using(name), np.errstate(all="ignore"):
                power[name, steps] = rate_shapes()["seed"].run(m, s, steps=steps).power_W[0]
        assert power["numpy", steps] == pytest.approx(power["compiled", steps], rel=1e-12)
    assert power["numpy", 40] == pytest.approx(power["numpy", 160], rel=1e-7)


def test_an_infinite_branch_modulus_leaves_the_curves_that_do_not_read_it():
    """The compiled engine reads a curve along a step as c0 + c1 s1 + c2 s2 with only the stresses it reads: a
    branch of infinite modulus (s1 inf) leaves breakdown and the output voltage as they are (0 inf was nan)."""
    m, s = deg.load(EXAMPLE).batch(1)
    m = replace(m, branches=Branches(np.array([[np.inf, 26530.0, 10830.0]]), np.array([[0.6074, 6.56, 61.25]])))
    s = replace(s, lambda_m=np.array([4.0]), lambda_min=np.array([2.5]), phi_in_V=np.array([2500.0]),
                phi_out_V=np.array([8e3]), force_control=np.array([True]), min_stress_Pa=np.array([2e3]),
                breakdown_safety=np.array([1.5]), cosine_profile=np.array([True]))
    out = {}
    for name in engines.ENGINES:
        with engines.using(name), np.errstate(all="ignore"):
            c = rate_shapes()["seed"].run(m, s, steps=40).summary_columns()
            out[name] = c["power_W"][0], c["d_prime_event"][0]
    assert np.isfinite(out["numpy"][0]) and out["numpy"][1] == out["compiled"][1] == "breakdown"
    assert out["numpy"][0] == pytest.approx(out["compiled"][0], rel=1e-10)


def test_the_compiled_edge_leaves_its_mode_where_the_numpy_edge_does():
    """compiled._leave against rate._Edge._leave over random levels (the cap, then the curves) with ties within
    and beyond the tie allowance, inf and nan among them, for every mode: the same gap, nan where numpy's is."""
    from degcli.core import compiled
    from degcli.core.rate import EDGE_CURVES, TIE_RTOL, _Edge

    rng = np.random.default_rng(31)
    n = 4000
    v = rng.uniform(-1.0, 2.0, (EDGE_CURVES + 1, n)) * 1e-5
    tied = rng.integers(0, EDGE_CURVES + 1, (2, n))
    v[tied[1], np.arange(n)] = v[tied[0], np.arange(n)] * (1.0 + rng.choice([0.0, 1e-16, -1e-16, 5e-12, -5e-12], n))
    special = rng.random(v.shape) < 0.05
    v = np.where(special, rng.choice([np.inf, -np.inf, np.nan], v.shape), v)
    mode = rng.integers(0, EDGE_CURVES + 2, n)
    with np.errstate(invalid="ignore"):
        expected = _Edge._leave(v, mode)
    got = np.array([compiled._leave(np.ascontiguousarray(v[:, j]), mode[j], TIE_RTOL) for j in range(n)])
    np.testing.assert_array_equal(got, expected)


def test_a_curve_falling_steeply_through_the_cap_to_no_charge_is_taken_alike():
    """A pure-shear strip whose transverse tension curve falls through the charge held and on to zero within one
    step: the corner search's tolerance in time is coarser in level than the tie allowance, so the next piece starts
    past the crossing (core.roots.find_root(past=True)), not on either side of it by the rounding (before: the mode
    flip-flopped until the corners ran out, and the engines' leakage differed by 1.5e-5). Two-term Ogden films near
    their limits, high leakage on some (a scenario of the review's random search)."""
    from degcli.core.materials import Hyperelastic

    n, seed = 8, 1509
    membrane, spec = deg.load(EXAMPLE).batch(n)
    membrane = replace(membrane, loading=PureShear(np.random.default_rng(seed).uniform(1.0, 3.0, n)))
    rng = np.random.default_rng(seed)
    membrane = replace(membrane, material=Hyperelastic("ogden", {
        "mu": np.stack([rng.uniform(10e3, 30e3, n), rng.uniform(0.1, 10, n)], 1),
        "alpha": np.stack([rng.uniform(1.2, 2.5, n), rng.uniform(4, 7, n)], 1)}))
    lk = membrane.leakage
    sigma = np.where(rng.random(n) < 0.5, lk.sigma_0_S_per_m * rng.choice([1, 30, 1000, 1e5], n), 0.0)
    membrane = replace(membrane, leakage=Leakage(sigma * np.ones(n), lk.field_scale_V_per_m * np.ones(n)))
    lam_m = rng.uniform(2.6, 5.5, n)
    spec = replace(spec, frequency_Hz=rng.choice([0.05, 0.3, 1.0, 3.0, 10.0], n) * rng.uniform(0.8, 1.2, n),
                   lambda_m=lam_m, lambda_min=np.minimum(rng.uniform(1.1, 2.6, n), lam_m - 0.3),
                   phi_in_V=np.exp(rng.uniform(np.log(300), np.log(12000), n)), force_control=rng.random(n) < 0.4,
                   min_stress_Pa=rng.choice([0.0, 2e3, 1e4], n),
                   phi_out_V=np.where(rng.random(n) < 0.5, rng.uniform(3e3, 2e4, n), np.nan),
                   breakdown_safety=rng.choice([1.0, 1.5, 3.0], n), cosine_profile=rng.random(n) < 0.5,
                   stretch_fraction=rng.choice([0.02, 0.2, 0.5, 0.8, 0.98], n))
    runs = {}
    for name in engines.ENGINES:
        with engines.using(name), np.errstate(all="ignore"):
            runs[name] = rate_shapes()["seed"].run(membrane, spec, steps=40)
    a, b = runs["numpy"], runs["compiled"]
    for key in ("leakage_J", "viscous_J", "harvested_J"):
        _close(getattr(a, key), getattr(b, key), key)
