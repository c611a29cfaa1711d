"""Per-day bioreactor protocol: the permeation velocity and the platen height of each day.

`protocol.permeation.velocity_um_per_s` and `protocol.precompression.height_mm` are one number
(every day) or a list of `protocol.growth.days + 1` values for days 0 .. N (validated in the
schema). Day d's permeation runs at velocity(d) with the platen at height(d); velocity 0 is a rest
day (no flow: the day's state is the drained bioreactor state, the trigger sees zero flux). The
precompression goes to height(0); after the growth of day d the specimen is re-equilibrated at
height(d) and, if height(d + 1) differs, the platen is moved drained to height(d + 1), so that
`checkpoints/day_{d+1}` is the state in which day d + 1's permeation starts. The day index alone
decides both values, so a resumed run repeats an uninterrupted one.

The growth rates `protocol.growth.rates_percent_per_day.<unstimulated|stimulated>.<pg|col>` are per
increment: one number or a list of `protocol.growth.days` values, entry t for the increment from day t
to t + 1 (the marker's ``per = "increment"``); :mod:`cgfem.growth.params` reads them.
"""

from __future__ import annotations

import copy

from cgfem.config.keys import get, key_type, leaf_keys, per_day_marker, set_value

__all__ = ["PER_DAY_KEYS", "per_day_value", "platen_height_mm", "resume_views", "schedule_table",
           "velocity_um_per_s"]

#: the keys that take a number or a list of per-day numbers (marked in the schema)
PER_DAY_KEYS = tuple(k for k in leaf_keys() if key_type(k) == "per_day")


def per_day_value(value: float | tuple[float, ...], day: int) -> float:
    """The value of a per-day key on `day` (or of a per-increment key for increment `day`; a scalar
    applies to every day)."""
    return float(value[day]) if isinstance(value, tuple) else float(value)


def velocity_um_per_s(cfg, day: int) -> float:
    """Prescribed supply-face Darcy flux of `day` (um/s)."""
    return per_day_value(cfg.protocol.permeation.velocity_um_per_s, day)


def platen_height_mm(cfg, day: int) -> float:
    """Supply-platen position during `day`'s permeation (mm)."""
    return per_day_value(cfg.protocol.precompression.height_mm, day)


def schedule_table(cfg) -> list[tuple[int, float, float]]:
    """(day, velocity um/s, platen height mm) for days 0 .. protocol.growth.days."""
    return [(d, velocity_um_per_s(cfg, d), platen_height_mm(cfg, d))
            for d in range(cfg.protocol.growth.days + 1)]


def _expand(dump: dict, cfg, n_days: int) -> dict:
    """`dump` (cfg.model_dump()) with the per-day keys as lists over days 0 .. n_days (the
    per-increment keys over increments 0 .. n_days - 1)."""
    out = copy.deepcopy(dump)
    for key in PER_DAY_KEYS:
        n = per_day_marker(key).values(n_days)
        set_value(out, key, [per_day_value(get(cfg, key), d) for d in range(n)])
    return out


def resume_views(old_cfg, new_cfg) -> tuple[dict, dict]:
    """The two configs' dumps for the --resume comparison: per-day schedules compared on the days
    both configs simulate (a scalar equals a constant list; a longer run may extend a list)."""
    n = min(old_cfg.protocol.growth.days, new_cfg.protocol.growth.days)
    return _expand(old_cfg.model_dump(), old_cfg, n), _expand(new_cfg.model_dump(), new_cfg, n)
