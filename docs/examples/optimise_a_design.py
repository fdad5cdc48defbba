# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     name: python3
# ---

# %% [markdown]
# # From a config to an optimised design
#
# This notebook loads the seed configuration (VHB 4910), looks at its cycle and its limits, finds the
# priming voltage and stretch that harvest the most within every limit with a breakdown margin of 1.2,
# and writes the optimised config. Open it with `jupytext --to notebook optimise_a_design.py`, or run it
# as a script.

# %%
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

import degcli as deg

design = deg.load("configs/vhb4910.toml")
run = deg.run_cycle(design)
print(f"{design.name}: {run.harvested_J:.4f} J per cycle")

# %% [markdown]
# ## How far is the seed from its limits?
#
# `check_limits` gives the margin of every limit at every state and along every leg, and the operating
# window of the priming voltage.

# %%
report = deg.check_limits(design)
print("within limits:", report.within_limits)
print("window:", report.window)

# %% [markdown]
# ## The best design with a breakdown margin of 1.2
#
# We vary the priming voltage (its default range follows the stretch's) and the stretch at b and c.

# %%
best = deg.optimize(design, vary=["phi_in", ("lambda_m", 2.0, 5.0)], margins=["breakdown=1.2"])
print(best.best, f"{best.objective:.4f} J, binding: {best.binding}")

# %% [markdown]
# ## Its cycle, and the config to build it from

# %%
fig, ax = plt.subplots(figsize=(7, 5))
deg.figures.stress_stretch(best.run.result, ax=ax)
out = Path(tempfile.mkdtemp()) / "optimised.toml"
best.write(out)
print(deg.run_cycle(deg.load(out)).harvested_J)
