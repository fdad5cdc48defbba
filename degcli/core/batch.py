"""Many designs at once: the cycle engine over chunks, keeping memory bounded, on every core.

The chunks run in a thread pool: numpy releases the GIL inside its array operations, so the
threads compute in parallel. Each design's result depends on that design alone, so chunking
and threading change no number.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from . import limits
from .cycle import CycleSpec, run_seed_cycle
from .membrane import Membrane

DEFAULT_CHUNK = 16384

#: Per-design summary arrays returned by :func:`summarise_cycles` (SI units).
SUMMARY_KEYS = (
    "harvested_J", "d_prime_stretch", "d_prime_voltage_V", "event", "infeasible", "balance_residual",
    "charge_C", "stretch_work_J", "breakdown_margin", "tension_margin_Pa", "within_limits",
)


def _summarise_chunk(membrane: Membrane, spec: CycleSpec) -> dict[str, np.ndarray]:
    r = run_seed_cycle(membrane, spec)
    m, s = r.membrane, r.spec
    # margins at c, where the charge is loaded (d' lies on the limit its event names, by construction)
    bd = limits.breakdown_ratio(m, r.stretch["c"], r.displacement["c"], s.breakdown_safety)
    tm = limits.tension_margin(m, r.stretch["c"], r.displacement["c"], s.min_stress_Pa)
    within = ~r.started_outside & (s.lambda_m <= m.rupture_stretch * (1 + limits.BOUNDARY_RTOL))
    return {
        "harvested_J": r.harvested_J, "d_prime_stretch": r.stretch["d_prime"],
        "d_prime_voltage_V": r.voltage_V("d_prime"), "event": r.event, "infeasible": r.started_outside,
        "balance_residual": r.balance_residual, "charge_C": r.charge_C("c"), "stretch_work_J": r.stretch_work_J,
        "breakdown_margin": bd, "tension_margin_Pa": tm, "within_limits": within,
    }


def summarise_cycles(membrane: Membrane, spec: CycleSpec, chunk: int = DEFAULT_CHUNK,
                     workers: int | None = None, progress=None) -> dict[str, np.ndarray]:
    """Run the seed cycle for a batch of n designs (membrane and spec arrays of shape (n,)).

    chunk: designs per chunk (bounds memory); workers: threads (default: the machine's cores);
    progress: optional callable(done_designs) called as chunks finish.
    Returns the arrays of :data:`SUMMARY_KEYS`, shape (n,).
    """
    n = int(np.size(spec.lambda_m))
    starts = list(range(0, n, chunk))
    out = {k: None for k in SUMMARY_KEYS}

    def work(start):
        idx = np.arange(start, min(start + chunk, n))
        return idx, _summarise_chunk(membrane.take(idx), spec.take(idx))

    workers = workers or os.cpu_count() or 1
    done = 0
    with ThreadPoolExecutor(max_workers=min(workers, max(1, len(starts)))) as pool:
        for idx, part in pool.map(work, starts):
            for k, v in part.items():
                if out[k] is None:
                    out[k] = np.empty(n, dtype=v.dtype)
                out[k][idx] = v
            done += idx.size
            if progress is not None:
                progress(done)
    return out
