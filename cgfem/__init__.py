"""cgfem: cartilage growth finite element model of explants in a steady-state permeation bioreactor.

`cgfem.evaluate(cfg)` runs a config's protocol in memory (`cgfem.evaluation`). It is imported on
first use, so that `import cgfem` (and `cgfem validate`) loads no numerical module.
"""

from cgfem.version import __version__

__all__ = ["__version__", "evaluate"]


def __getattr__(name):
    if name == "evaluate":
        from cgfem.evaluation import evaluate

        globals()["evaluate"] = evaluate
        return evaluate
    raise AttributeError(f"module 'cgfem' has no attribute {name!r}")
