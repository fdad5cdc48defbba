"""Configuration: TOML files validated with pydantic, values with units, and the bridge to the core.

A config has three tables, ``[material]`` (with ``[material.breakdown]``), ``[geometry]``
and ``[cycle]``; ``configs/vhb4910.toml`` is the commented example. Every dimensional
value is a plain number in SI units or a string with units ("40 mm"). After
validation all values are SI floats.

Errors are :class:`~degcli.errors.ConfigError`, whose message is one line naming the file, the key
and what is wrong. By concern: ``fields`` (unit-aware values), ``schema`` (the tables), ``domain`` (checks
of the design's physics), ``wording`` (pydantic's errors as one line), ``files`` (reading a file).
"""

from ..errors import ConfigError
from .domain import VALID_FIELD, breakdown_field_problem, check_design_domain, check_timing
from .fields import MAX_BRANCHES, STRETCH_RANGE, VACUUM_PERMITTIVITY_F_PER_M, Dim, field_dim, quantity
from .files import BUNDLED_CONFIG, load_config, read_config
from .schema import (DISTRIBUTIONS, BreakdownConfig, CycleConfig, DegConfig, FitCovarianceConfig, GeometryConfig,
                     LeakageConfig, MaterialConfig, TimingConfig, UncertaintyConfig, ViscoelasticConfig,
                     loading_names, model_names, parameter_names, shape_names)
from .wording import describe_errors, parse_config

__all__ = ["ConfigError", "VALID_FIELD", "breakdown_field_problem", "check_design_domain", "check_timing",
           "MAX_BRANCHES", "STRETCH_RANGE", "VACUUM_PERMITTIVITY_F_PER_M", "Dim", "field_dim", "quantity",
           "BUNDLED_CONFIG", "load_config", "read_config", "DISTRIBUTIONS", "BreakdownConfig", "CycleConfig",
           "DegConfig", "FitCovarianceConfig", "GeometryConfig", "LeakageConfig", "MaterialConfig", "TimingConfig",
           "UncertaintyConfig", "ViscoelasticConfig", "loading_names", "model_names", "parameter_names",
           "shape_names", "describe_errors", "parse_config"]
