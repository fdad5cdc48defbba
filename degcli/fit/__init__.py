"""Fitting material parameters from test data: tensile curves, breakdown fields, capacitance."""
