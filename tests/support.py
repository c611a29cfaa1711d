"""Helpers shared by the tests (importable because pytest's pythonpath includes tests/)."""

from cgfem.config import load_config_dict


def small_config(overrides=None, **mesh):
    """Paper-default config on a small mesh; `overrides` is a nested dict merged on top."""
    d = {"name": "test", "mesh": {"n_thickness": 3, "n_radial": 3, **mesh}}
    for key, val in (overrides or {}).items():
        d[key] = {**d.get(key, {}), **val} if isinstance(val, dict) else val
    return load_config_dict(d)
