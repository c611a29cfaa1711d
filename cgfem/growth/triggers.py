"""Growth triggers at element centroids (paper Sec. 2.5): on/off, dose independent."""

from __future__ import annotations

import numpy as np


def stimulated_mask(trigger, cf) -> np.ndarray:
    """(nel,) bool: elements whose trigger value exceeds the threshold on this day's steady state.

    permeation_velocity: |w| (Darcy flux, um/s) or |w| / phi_f (`velocity: relative`)
    tresca: sigma_max - sigma_min of the solid-matrix stress (or half of it), MPa
    none: no element is stimulated.
    """
    value = trigger_value(trigger, cf)
    if value is None:
        return np.zeros(cf.J.shape[0], dtype=bool)
    return value > trigger_threshold(trigger)


def trigger_value(trigger, cf):
    kind = trigger.kind
    if kind == "none":
        return None
    if kind == "permeation_velocity":
        w = np.linalg.norm(cf.w, axis=1) * 1e3      # mm/s -> um/s
        if getattr(trigger, "velocity", "darcy") == "relative":
            w = w / (1.0 - cf.phi_s)
        return w
    if kind == "tresca":
        return cf.tresca(getattr(trigger, "tresca", "difference") == "half")
    raise ValueError(f"unknown trigger kind {kind!r}")


def trigger_threshold(trigger) -> float:
    if trigger.kind == "permeation_velocity":
        return float(trigger.threshold_um_per_s)
    if trigger.kind == "tresca":
        return float(trigger.threshold_MPa)
    return np.inf
