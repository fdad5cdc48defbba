"""Checks of a whole design's physics that a table alone cannot make: the film's stability and breakdown law
over the stretches its cycle visits, and a dissipative film's timing."""

from __future__ import annotations

import numpy as np


def check_geometry(cfg) -> None:
    """Raise ValueError when the cycle does not fit the geometry: a balloon or a diaphragm is stretched
    equal-biaxially and driven by a pressure (or its volume held), and a diaphragm is flat at its
    prestretch, the least stretch of its cycle (lambda_min defaults to it)."""
    g, c = cfg.geometry, cfg.cycle
    if g.kind == "sheet":
        for held in ("pressure_min", "pressure_max"):
            if getattr(c, held) is not None:
                raise ValueError(f"cycle.{held}: a sheet has no pressure (a balloon or a diaphragm does); give "
                                 f"{'lambda_m' if held == 'pressure_max' else 'lambda_min'}")
        if c.mechanical_control == "pressure":
            raise ValueError("cycle.mechanical_control: a sheet has no pressure; \"pressure\" drives a balloon or a "
                             "diaphragm ([geometry] kind), a sheet is under \"stretch\" or \"force\" control")
        return
    if c.loading != "equibiaxial":
        raise ValueError(f"cycle.loading: a {g.kind} is stretched equal-biaxially; loading = {c.loading!r} is a "
                         "sheet's")
    if c.mechanical_control == "force":
        raise ValueError(f"cycle.mechanical_control: a {g.kind} is driven by a pressure: \"pressure\" (the rig "
                         "holds the pressure) or \"stretch\" (it holds the volume), not \"force\"")
    flat = g.flat_stretch
    if c.pressure_min is not None or c.pressure_max is not None:
        _stretches_from_pressures(cfg)
    if "lambda_min" not in c.model_fields_set and c.pressure_min is None:
        c.lambda_min = flat  # a diaphragm's cycle starts flat by default
    elif c.lambda_min < flat * (1 - 1e-12):
        raise ValueError(f"cycle.lambda_min: {c.lambda_min:g} is below the {g.kind}'s prestretch ({flat:g}), where "
                         "it is flat: its stretch is at least that" if g.kind == "diaphragm" else
                         f"cycle.lambda_min: {c.lambda_min:g} is below 1: a {g.kind} is stretched at least to its "
                         "unstretched radius")
    if c.lambda_m <= c.lambda_min:
        if c.pressure_max is not None:  # lambda_m came from it: name what the user wrote
            raise ValueError(f"cycle.pressure_max: {c.pressure_max:g} Pa holds the uncharged {g.kind} at stretch "
                             f"{c.lambda_m:g}, not above lambda_min ({c.lambda_min:g}): give a larger pressure")
        raise ValueError(f"cycle.lambda_m: must exceed lambda_min ({c.lambda_min:g}), got {c.lambda_m:g}")


def _stretches_from_pressures(cfg) -> None:
    """Set lambda_min and lambda_m from the uncharged film's pressures pressure_min and pressure_max (on its
    stable branch, below the snap-through), or raise ValueError naming the pressure beyond it."""
    from ..core.breakdown import BreakdownFit
    from ..core.materials import Hyperelastic
    from ..core.membrane import Membrane
    from ..core.ports import port_for, stretch_at_pressure

    g, c, m = cfg.geometry, cfg.cycle, cfg.material
    port = port_for(g.kind, g.radius, g.L3, g.prestretch)
    side = float(np.sqrt(port.reference_area_m2))
    film = Membrane(Hyperelastic(m.model, m.parameters), m.permittivity_F_per_m,
                    BreakdownFit(np.asarray([1.0]), (1.0, np.inf)), side, side, g.L3, port=port)
    for held, stretch in (("pressure_min", "lambda_min"), ("pressure_max", "lambda_m")):
        P = getattr(c, held)
        if P is None:
            continue
        lam, snap = stretch_at_pressure(port, film, P)
        if not np.isfinite(lam[0]):
            raise ValueError(f"cycle.{held}: {P:g} Pa is beyond the uncharged {g.kind}'s stable branch from flat: its "
                             f"pressure peaks at {snap[0]:g} Pa (the snap-through) before it reaches {P:g} Pa")
        setattr(c, stretch, float(lam[0]))  # (check_geometry then checks lambda_m > lambda_min)


def check_timing(cfg) -> None:
    """Raise ValueError when a dissipative film has no cycle timing, or its shape does not run in time."""
    m, c = cfg.material, cfg.cycle
    blocks = [name for name in ("viscoelastic", "leakage") if getattr(m, name) is not None]
    if not blocks:
        return
    if c.timing is None:
        raise ValueError(f"cycle.timing: missing; [material.{blocks[0]}] needs the cycle's timing "
                         "([cycle.timing] frequency = \"0.5 Hz\" or period = \"2 s\")")
    from ..core.kinematics import LOADINGS

    if LOADINGS[c.loading].free and c.timing.profile != "linear":
        raise ValueError(f"cycle.timing.profile: a {LOADINGS[c.loading].label} strip runs in time with "
                         f"profile = \"linear\" only, got \"{c.timing.profile}\"")
    from ..core.cycles import rate_shapes

    shapes = rate_shapes()
    if c.shape not in shapes:
        raise ValueError(f"cycle.shape: the {c.shape} cycle does not run in time yet (a film with "
                         f"[material.{blocks[0]}] needs one of: {', '.join(shapes)})")


#: the breakdown fields a film may have [V/m]
VALID_FIELD = (1e3, 1e12)


def breakdown_field_problem(breakdown, stretches, where: str) -> str | None:
    """Why the breakdown law is not a valid field (positive, within :data:`VALID_FIELD`) at the breakdown
    stretches given (``where`` says which they are), or None."""
    u = np.asarray(stretches, float)
    with np.errstate(all="ignore"):
        eb = np.polyval(np.asarray(breakdown.coefficients, float), u)
        eb_si = eb * breakdown.scale_to_V_per_m
    bad = np.flatnonzero(~(eb > 0))
    if bad.size:
        return (f"material.breakdown.coefficients: the breakdown field is not positive at stretch "
                f"{u[bad[0]]:.4g}, {where} [{u.min():.4g}, {u.max():.4g}]")
    lo_e, hi_e = VALID_FIELD
    bad = np.flatnonzero(~((eb_si >= lo_e) & (eb_si <= hi_e)))
    if bad.size:
        return (f"material.breakdown.coefficients: the breakdown field is {eb_si[bad[0]]:.4g} V/m at stretch "
                f"{u[bad[0]]:.4g}, outside the valid range ({lo_e:g} to {hi_e:g} V/m)")
    return None


def check_design_domain(cfg) -> None:
    """Raise ValueError (key: message) when the breakdown field is not positive over the stretches
    the cycle visits, the film's stress is not positive when stretched, or the model is undefined
    (e.g. a Gent film locks) before lambda_m."""
    from ..core.materials import Hyperelastic

    from ..core.kinematics import loading

    lo, hi = cfg.cycle.lambda_min, cfg.cycle.lambda_m
    lam = np.linspace(lo, hi, 512)
    mode = loading(cfg.cycle.loading, cfg.cycle.transverse_stretch)
    u = np.sqrt(lam * mode.uncharged_transverse(lam)) * np.ones_like(lam)  # where the fit is evaluated
    problem = breakdown_field_problem(cfg.material.breakdown, u, "inside the stretches the cycle visits")
    if problem:
        raise ValueError(problem)
    m = cfg.material
    mat = Hyperelastic(m.model, m.parameters)
    tension = "equal-biaxial" if mode.symmetric else mode.label
    lock = float(np.ravel(mode.max_stretch(mat))[0])
    if hi >= lock:
        detail = ", ".join(f"{k}={v:g}" for k, v in m.parameters.items() if not isinstance(v, list))
        raise ValueError(f"cycle.lambda_m: the {m.model} film locks at stretch {lock:.4g} ({detail}); "
                         f"lambda_m={hi:g} is beyond it")
    if lo < 1.0:  # a membrane carries no compression: below its slack stretch it wrinkles, and W is not its energy
        with np.errstate(all="ignore"):
            s_lo = mode.stress(mat, lam[lam < 1.0])
        if not np.all(s_lo > 0):
            grid = np.linspace(min(lo, 0.999), 1.0, 4001)
            with np.errstate(all="ignore"):
                slack = np.flatnonzero(~(mode.stress(mat, grid) > 0))
            least = grid[min(slack[-1] + 1, grid.size - 1)] if slack.size else lo
            raise ValueError(f"cycle.lambda_min: the film is compressed in plane at stretch {lo:g} (its "
                             f"{tension} stress is not a tension there; a membrane wrinkles): lambda_min must "
                             f"be at least {least:.4g}")
    taut = lam[lam > 1.0]
    if taut.size:
        with np.errstate(all="ignore"):
            s = mode.stress(mat, taut)
            ds = mode.stress_derivative(mat, taut)
        bad = np.flatnonzero(~(s > 0))
        if bad.size:
            raise ValueError(f"material: the {m.model} model's {tension} stress is not positive at "
                             f"stretch {taut[bad[0]]:.4g} (a stretched film must pull back); check its parameters")
        bad = np.flatnonzero(~(ds > 0))
        if bad.size:
            first, last = taut[bad[0]], taut[bad[-1]]
            raise ValueError(f"material: the {m.model} model is unstable (Drucker) in {tension} tension: "
                             f"its stress falls between stretch {first:.4g} and {last:.4g}, inside the cycle's "
                             f"[{lo:g}, {hi:g}]; refit on data reaching them")
