"""The transverse prestretch of a pure-shear strip

The same film clamped across its width at lambda2 = 1 .. 3: how the most it harvests within its limits
(the envelope) depends on the width it is clamped at.
"""
import degcli as deg

design = deg.load("configs/pure_shear.toml").replace(shape="envelope")
table = deg.sweep(design, "transverse_stretch", 1.0, 3.0, steps=21)
fig = deg.figures.sweep(table)  # the harvest, and the margins below it
