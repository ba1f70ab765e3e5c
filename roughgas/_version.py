"""The version of roughgas (one place; the package metadata and run.json read it)."""
__version__ = "0.1.0"
