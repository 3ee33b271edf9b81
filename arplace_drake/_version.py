"""The package's version: the one place it is written (pyproject.toml and models/package.xml read it)."""

__version__ = "0.2.0"
