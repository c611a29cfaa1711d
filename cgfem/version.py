"""The version of cgfem (one place: the package, run.json and `cgfem --version` read it)."""

__version__ = "0.1.0"
