"""The package version: one definition, which the build reads too (pyproject.toml), so the
installed metadata and ``tops.__version__`` never differ."""

__version__ = "0.1.0"
