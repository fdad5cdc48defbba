"""Many designs at once: the cycle engine over chunks, keeping memory bounded, on every core.

The chunks run in a thread pool: numpy releases the GIL inside its array operations, so the
threads compute in parallel. Each design's result depends on that design alone, so chunking
and threading change no number.
"""

from __future__ import annotations

import contextvars
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .cycles import CycleSpec, runs_in_time, shape_class
from .membrane import Membrane
from .verdict import verdict

DEFAULT_CHUNK = 16384
#: designs per chunk of cycles run in time, by the engine that steps them (``core.engines``). Each chunk keeps
#: its legs sampled in time (steps x stages x designs arrays). The numpy engine pays its steps' Python
#: overhead once per chunk, so it wants large ones (2048 designs in one thread: 193 designs/s in chunks of
#: 256, 385 of 1024, 450 of 2048); the compiled engine's chunk is arithmetic, about the same per design from
#: 64 designs up, so its chunks are small enough for a sweep of a few thousand designs to use every core
#: (2048 designs on two processes: 428 designs/s in one chunk of 2048, 887 in chunks of 512)
RATE_CHUNK = {"numpy": 2048, "compiled": 512}


def chunking(in_time: bool, chunk: int | None = None, workers: int | None = None) -> tuple[int, int]:
    """Designs per chunk and threads of a run of many designs (``chunk``, ``workers`` kept when given).
    Cycles run in time: RATE_CHUNK of the engine on one thread, since a chunk's evaluation between its time loops holds
    the GIL much of the time (a streamed sweep runs chunks on processes instead, ``sweeps.stream_sweep``).
    Elastic cycles: DEFAULT_CHUNK on every core."""
    if in_time:
        from .engines import engine

        return chunk or RATE_CHUNK[engine()], workers or 1
    return chunk or DEFAULT_CHUNK, workers or os.cpu_count() or 1

def summarise(result, envelope: bool = False) -> dict[str, np.ndarray]:
    """The per-design summary columns of a batch of cycles (SI): harvest (per cycle, per volume, per mass),
    the shape's own columns (``CycleResult.summary_columns``), the verdict and the balance residual; with
    ``envelope`` (it costs a second run of every design) the envelope and the fraction of it harvested (nan
    for a design beyond its limits: no allowed cycle converts what it would)."""
    within = verdict(result).within_limits
    out = {
        "energy_J.harvested": result.harvested_J,
        "energy_density.J_per_m3": result.harvested_J_per_m3,
        "energy_density.J_per_g": result.harvested_J_per_g,
        **result.summary_columns(),
    }
    if result.membrane.port.pressure_driven:  # a balloon's or a diaphragm's driver: its largest pressure and volume
        keys = [st.key for st in result.states]
        out["pressure_max_Pa"] = np.max([np.broadcast_to(result.pressure_Pa(k), (result.size,)) for k in keys], axis=0)
        out["volume_max_m3"] = np.max([np.broadcast_to(result.volume_m3(k), (result.size,)) for k in keys], axis=0)
    if envelope:
        out["envelope_J"] = np.asarray(result.envelope_J, float) * np.ones(result.size)
        out["fraction_of_envelope"] = np.where(within, result.fraction_of_envelope, np.nan)
    out["within_limits"] = within
    out["balance_residual"] = result.balance_residual
    return out


def summarise_cycles(membrane: Membrane, spec: CycleSpec, shape: str = "seed", chunk: int | None = None,
                     workers: int | None = None, progress=None) -> dict[str, np.ndarray]:
    """Run a cycle shape for a batch of n designs (membrane and spec arrays of shape (n,)).

    chunk: designs per chunk (bounds memory), workers: threads (defaults: :func:`chunking`);
    progress: optional callable(done_designs) called as chunks finish.
    Returns the summary columns (see :func:`summarise`), arrays of shape (n,).
    """
    n = int(np.size(spec.lambda_m))
    chunk, workers = chunking(runs_in_time(membrane, spec), chunk, workers)
    starts = list(range(0, n, chunk))
    run = shape_class(membrane, spec, shape).run
    out: dict[str, np.ndarray] = {}

    def work(start):
        idx = np.arange(start, min(start + chunk, n))
        return idx, summarise(run(membrane.take(idx), spec.take(idx)))

    done = 0
    contexts = [contextvars.copy_context() for _ in starts]  # each chunk in the caller's context (its engine)
    with ThreadPoolExecutor(max_workers=min(workers, max(1, len(starts)))) as pool:
        for idx, part in pool.map(lambda ctx, start: ctx.run(work, start), contexts, starts):
            for k, v in part.items():
                if k not in out:
                    out[k] = np.empty(n, dtype=v.dtype)
                out[k][idx] = v
            done += idx.size
            if progress is not None:
                progress(done)
    return out
