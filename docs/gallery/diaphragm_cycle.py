"""An inflated diaphragm's cycle in the plane of its driver

The seed's film in a frame (configs/diaphragm.toml): the cycle in the pressure-volume plane, over the
uncharged film's curve, the breakdown limit and the locus past which a held pressure loses stability.
"""
import degcli as deg

run = deg.run_cycle("configs/diaphragm.toml")
print(f"harvested {run.harvested_J * 1e3:.3f} mJ; oint p dV = {run.to_dict()['pressure_volume_work_J'] * 1e3:.3f} mJ")
fig = deg.figures.pressure_volume(run.result).figure
