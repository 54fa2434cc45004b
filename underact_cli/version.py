"""The package's version (``pyproject.toml`` reads it from here): stored in every result file and in the plan
cache's keys."""

__version__ = "0.1.0"
