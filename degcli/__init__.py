"""deg: design dielectric elastomer generator (DEG) cycles."""

__version__ = "0.1.0"
