"""deg: design dielectric elastomer generator (DEG) cycles.

The public API (docs/api.md)::

    import degcli as deg
    design = deg.load()                  # the bundled seed config, or deg.load("design.toml")
    deg.run_cycle(design).harvested_J
    deg.check_limits(design).within_limits
    deg.sweep(design, "lambda_m", 1.5, 5.0, steps=200).to_pandas()
    deg.open_sweep("big.parquet")        # deg sweep --out-data: a grid as xarray, a sample as pandas
    deg.compare(design).rows()           # every cycle shape against the envelope
    deg.optimize(design, vary=["phi_in", ("lambda_m", 1.5, 5.0)]).best
    deg.uq(design, samples=10000, sensitivity=True)   # the spread of the harvest, P(within limits), Sobol
    deg.fit_tensile("uniaxial.csv", model="ogden").toml   # and fit_viscoelastic, fit_breakdown, fit_permittivity
    deg.figures.stress_stretch(deg.run_cycle(design).result, ax=ax)
    deg.engine()                         # what steps cycles in time: "compiled" (numba) or "numpy"
    with deg.using_engine("numpy"): ...  # the reference engine inside the block (or DEG_ENGINE=numpy)
    deg.reuse_freed_memory()             # this process keeps the large blocks it frees (as `deg` does)

Names are imported on first use, so ``import degcli`` (and ``deg --help``) stays fast.
"""

__version__ = "0.1.0"

_API = {
    "load": ("degcli.api", "load"),
    "run_cycle": ("degcli.api", "run_cycle"),
    "check_limits": ("degcli.api", "check_limits"),
    "dead_load": ("degcli.api", "dead_load"),
    "sweep": ("degcli.api", "sweep"),
    "open_sweep": ("degcli.api", "open_sweep"),
    "compare": ("degcli.api", "compare"),
    "optimize": ("degcli.api", "optimize"),
    "uq": ("degcli.api", "uq"),
    "pareto": ("degcli.api", "pareto"),
    "materials": ("degcli.api", "materials"),
    "material_toml": ("degcli.api", "material_toml"),
    "material_models": ("degcli.api", "material_models"),
    "fit_tensile": ("degcli.fitting", "fit_tensile"),
    "fit_viscoelastic": ("degcli.fitting", "fit_viscoelastic"),
    "fit_breakdown": ("degcli.fitting", "fit_breakdown"),
    "fit_permittivity": ("degcli.fitting", "fit_permittivity"),
    "FitReport": ("degcli.fitting", "FitReport"),
    "Comparison": ("degcli.api", "Comparison"),
    "CycleRun": ("degcli.api", "CycleRun"),
    "LimitsReport": ("degcli.api", "LimitsReport"),
    "SweepResult": ("degcli.api", "SweepResult"),
    "Design": ("degcli.design", "Design"),
    "ConfigError": ("degcli.errors", "ConfigError"),
    "ParameterError": ("degcli.errors", "ParameterError"),
    "OutputExists": ("degcli.errors", "OutputExists"),
    "figures": ("degcli.present.plots", None),
    "engine": ("degcli.core.engines", "engine"),
    "using_engine": ("degcli.core.engines", "using"),
    "reuse_freed_memory": ("degcli.memory", "reuse_freed_memory"),
}

__all__ = list(_API)


def __getattr__(name):
    if name not in _API:
        raise AttributeError(f"module 'degcli' has no attribute {name!r}")
    import importlib

    module, attr = _API[name]
    mod = importlib.import_module(module)
    return mod if attr is None else getattr(mod, attr)
