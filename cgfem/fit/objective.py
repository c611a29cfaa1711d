"""The fit's model: values for the data at a parameter vector, the Jacobian by forward differences.

Parameters are numeric (float) config keys (:func:`check_params`), bounded by their schema
constraints (:func:`param_bounds`, from :func:`cgfem.config.keys.bounds`). Every model evaluation is
`cgfem.evaluate(cfg)` (the protocol of `cgfem run` in memory, no file written, quiet), with
postgrowth on the data's days; the values are read from its tables at full precision
(`cgfem.evaluation.table_values`). Jacobian: forward differences with
the relative step `REL_STEP` = 1e-3 of max(|x|, typical scale), backward where a bound is too close
(the reasons for the step size: :mod:`cgfem.fit`).
"""

from __future__ import annotations

import json
import time

import numpy as np

from cgfem.config import load_config_dict
from cgfem.config.keys import bounds as param_bounds
from cgfem.config.keys import get, key_type, schema_field, set_value, short_name, unknown_key
from cgfem.errors import ConfigError, InputError, NumericalError
from cgfem.fit.data import Measurement

__all__ = ["REL_STEP", "Model", "check_params", "jacobian", "param_bounds", "steps"]

REL_STEP = 1e-3          # relative forward-difference step (cgfem.fit)


# ----------------------------------------------------------------------------- parameters
def check_params(keys, cfg) -> list[str]:
    """The --param keys: numeric (float) config keys, each once; InputError otherwise. A per-day key
    (e.g. a growth rate) is numeric where the config gives it one number (not a per-day list)."""
    if not keys:
        raise InputError("--param: expected at least one numeric config key to fit, got none")
    seen = []
    for key in keys:
        unknown = unknown_key(key)
        if unknown:
            raise InputError(f"--param {unknown}")
        info = schema_field(key)
        if info is None or key_type(info) not in ("float", "per_day"):
            raise InputError(f"--param {key}: expected a numeric (float) config key, got a "
                             f"{'section' if info is None else 'non-float key'}")
        if get(cfg, key) is None:
            raise InputError(f"--param {key}: expected a key with a value in the config, got null "
                             f"(e.g. the threshold of another trigger kind, or decay_days of another rate law)")
        if isinstance(get(cfg, key), tuple):
            raise InputError(f"--param {key}: expected a key with one number in the config, got a list of "
                             f"{len(get(cfg, key))} per-day values")
        if key in seen:
            raise InputError(f"--param {key}: expected each key once, got it twice")
        seen.append(key)
    return seen


# ----------------------------------------------------------------------------- the model
class Model:
    """Model values for the data at a parameter vector: one `cgfem.evaluate` per evaluation."""

    def __init__(self, cfg, data: list[Measurement], keys: list[str], log=None, threads: int = 1):
        self.base = cfg.model_dump()
        # many short runs: one thread each is fastest (results do not depend on the thread count)
        self.base["solver"]["threads"] = int(threads)
        self.base["postgrowth"]["days"] = sorted({m.day for m in data if m.table != "daily"})
        self.base["output"]["vtu"] = False
        self.base["output"]["figures"] = False
        self.data, self.keys, self.log = data, keys, log
        self.cache: dict[tuple, np.ndarray] = {}
        self.evaluations = 0
        self.wall_s = 0.0

    def config(self, x):
        d = json.loads(json.dumps(self.base))      # a deep copy of plain values
        for k, v in zip(self.keys, x):
            set_value(d, k, float(v))
        try:
            return load_config_dict(d)
        except ConfigError as exc:
            raise InputError(f"fit: the trial point {dict(zip(self.keys, map(float, x)))} is not a "
                             f"valid config: {exc.messages[0]}") from None

    def __call__(self, x) -> np.ndarray:
        key = tuple(float(v) for v in x)
        if key in self.cache:
            return self.cache[key]
        from cgfem.evaluation import evaluate, table_values     # numerics load only for a model run

        cfg = self.config(x)
        t0 = time.perf_counter()
        r = evaluate(cfg, postgrowth=bool(cfg.postgrowth.days))
        if r.status != "done":
            raise NumericalError(f"fit: the model failed at {dict(zip(self.keys, key))}: {r.reason}")
        y = np.array(table_values(r, [(m.table, m.day, m.measure, m.slice) for m in self.data]))
        self.evaluations += 1
        self.wall_s += time.perf_counter() - t0
        self.cache[key] = y
        if self.log:
            chi2 = float((((y - self.values) / self.sd) ** 2).sum())
            shown = ", ".join(f"{short_name(k)} = {v:.6g}" for k, v in zip(self.keys, key))
            self.log(f"  evaluation {self.evaluations:3d}: chi2 = {chi2:.6g} ({shown}; "
                     f"{time.perf_counter() - t0:.1f} s)")
        return y

    @property
    def values(self):
        return np.array([m.value for m in self.data])

    @property
    def sd(self):
        return np.array([m.sd for m in self.data])


def steps(x, typ, lo, hi):
    """Forward-difference steps inside [lo, hi] (backward where a bound is too close)."""
    h = REL_STEP * np.maximum(np.abs(x), typ)
    h = np.where(x + h > hi, -h, h)
    return h


def jacobian(model, x, typ, lo, hi, idx=None):
    """d residual / d x by forward differences (columns idx of the full vector x)."""
    idx = range(x.size) if idx is None else idx
    f0 = (model(x) - model.values) / model.sd
    J = np.empty((f0.size, len(idx)))
    h = steps(x, typ, lo, hi)
    for j, i in enumerate(idx):
        xi = x.copy()
        xi[i] = x[i] + h[i]
        J[:, j] = ((model(xi) - model.values) / model.sd - f0) / h[i]
    return J
