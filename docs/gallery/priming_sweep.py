"""The harvest against the priming voltage

A sweep of phi_in at lambda_m = 4: the harvest rises with the priming voltage until breakdown stops it.
"""
import degcli as deg

table = deg.sweep(deg.load("configs/vhb4910.toml"), "phi_in", "0.5 kV", "6 kV", steps=60)
fig = deg.figures.sweep(table)  # the harvest, and the margins below it
print(table.best_row["cycle.phi_in"], table.best_row["energy_J.harvested"])
