"""The seed cycle in the stress-stretch plane

VHB 4910 stretched to 4 and primed at 1 kV: the cycle a -> b -> c -> d' -> a over the film's limit curves.
"""
import matplotlib.pyplot as plt

import degcli as deg

run = deg.run_cycle(deg.load("configs/vhb4910.toml"))
fig, ax = plt.subplots(figsize=(7, 5))
deg.figures.stress_stretch(run.result, ax=ax)
print(f"harvested {run.harvested_J:.4f} J per cycle")
