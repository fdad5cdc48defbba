"""Five cycle shapes against the envelope

Every cycle shape of one design in the voltage-charge plane, over the region the limits allow.
"""
import matplotlib.pyplot as plt

import degcli as deg

comparison = deg.compare(deg.load("configs/vhb4910.toml"))
fig, ax = plt.subplots(figsize=(7, 5))
deg.figures.compare(comparison, plane="voltage", ax=ax)
for row in comparison.rows():
    print(row["shape"], row["harvested_J"])
