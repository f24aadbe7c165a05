"""The package version, apart from ``fta/__init__`` so modules can read it without a cycle."""

__version__ = "0.2.0"
