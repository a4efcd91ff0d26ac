"""The package's version: the one source that ``pyproject.toml`` reads and saved files record."""

__version__ = "0.2.0"
