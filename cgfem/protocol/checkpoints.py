"""Checkpoints: the drained bioreactor state after each growth increment, as plain arrays.

`checkpoints/day_NNN.npz` holds the state with NNN growth increments (no pickle): the dof vector,
every per-element growth array and, from day 1 on, the warm start of the next day's steady solve,
so that a resumed run repeats an uninterrupted one exactly. Written to a temporary name and renamed
(`cgfem.io.atomic`), so a killed run never leaves a half-written checkpoint under the final name.
A checkpoint damaged afterwards (truncated, bad CRC, missing arrays, wrong day) is detected on
loading and named; `resume_point` then falls back to the newest good checkpoint whose earlier days
are complete in the tables.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cgfem.errors import InputError
from cgfem.io.atomic import atomic_path
from cgfem.growth.state import SpecimenGrowth

CHECKPOINT_VERSION = 1


@dataclass
class DayState:
    """The drained bioreactor state with `day` growth increments (what a checkpoint holds)."""

    day: int
    x: np.ndarray
    growth: SpecimenGrowth


def snapshot(state: DayState) -> DayState:
    """A copy of `state` holding exactly what `load_checkpoint` gives back for it (own contiguous
    arrays), so a day state kept in memory and one read from its checkpoint start the postgrowth
    experiments identically."""
    arrays = {k: np.array(v) for k, v in state.growth.to_arrays().items()}
    return DayState(int(state.day), np.array(state.x), SpecimenGrowth.from_arrays(arrays))


def checkpoint_path(run_dir: Path, day: int) -> Path:
    return Path(run_dir) / "checkpoints" / f"day_{day:03d}.npz"


_HASH_CACHE: dict = {}


def _config_hash(cfg) -> str:
    """config_hash(cfg), computed once per config object (a YAML dump costs more than a day's
    solve on small meshes; configs are frozen)."""
    from cgfem.config import config_hash

    hit = _HASH_CACHE.get(id(cfg))
    if hit is None or hit[0] is not cfg:
        if len(_HASH_CACHE) > 64:
            _HASH_CACHE.clear()
        hit = _HASH_CACHE[id(cfg)] = (cfg, config_hash(cfg))
    return hit[1]


def save_checkpoint(run_dir: Path, state: DayState, cfg, warm=None) -> Path:
    """`warm`: (yesterday's permeation state, its drained base), the Newton start of the next
    day's steady solve, so that a resumed run repeats an uninterrupted one exactly."""

    path = checkpoint_path(run_dir, state.day)
    extra = {} if warm is None else {"warm_x": warm[0], "warm_base": warm[1]}
    with atomic_path(path) as tmp:
        np.savez(tmp, version=CHECKPOINT_VERSION, day=state.day, x=state.x,
                 config_hash=np.array(_config_hash(cfg)), **extra, **state.growth.to_arrays())
    return path


class CorruptCheckpointError(InputError):
    """A checkpoint that cannot be read back (the message names the file and what is wrong)."""


_READ_ERRORS = (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile, TypeError)


def load_warm_start(path: Path):
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:
            if "warm_x" in z.files:
                return np.array(z["warm_x"]), np.array(z["warm_base"])
    except _READ_ERRORS as exc:
        raise CorruptCheckpointError(f"{path}: corrupt checkpoint ({_reason(exc)})") from None
    return None, None


def _reason(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def load_checkpoint(path: Path, nel: int, ndof: int) -> DayState:
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:
            # reading every array checks every member's CRC (a damaged byte anywhere is found)
            arrays = {name: np.array(z[name]) for name in z.files}
        state = DayState(int(arrays["day"]), arrays["x"], SpecimenGrowth.from_arrays(arrays))
    except _READ_ERRORS as exc:
        raise CorruptCheckpointError(f"{path}: corrupt or incompatible checkpoint ({_reason(exc)})") from None
    if state.x.size != ndof or state.growth.U.shape[0] != nel:
        raise InputError(f"{path}: checkpoint does not match the configured mesh")
    expected = _day_of(path)
    if expected is not None and state.day != expected:
        raise CorruptCheckpointError(f"{path}: corrupt checkpoint (holds day {state.day})")
    if not np.all(np.isfinite(state.x)):
        raise CorruptCheckpointError(f"{path}: corrupt checkpoint (non-finite state)")
    return state


def _day_of(path: Path) -> int | None:
    stem = Path(path).stem
    return int(stem[4:]) if stem.startswith("day_") and stem[4:].isdigit() else None


def resume_point(run_dir: Path, nel: int, ndof: int, complete_days: int, log=None):
    """(path, state, warm start) of the newest checkpoint that loads and whose earlier days are all
    in the tables (`complete_days` = days 0.. found whole there); damaged ones are named in `log`
    and renamed to `*.corrupt`. InputError if none is usable."""
    found = sorted((Path(run_dir) / "checkpoints").glob("day_[0-9][0-9][0-9].npz"), reverse=True)
    for path in found:
        day = _day_of(path)
        if day is None or day > complete_days:
            continue
        try:
            state = load_checkpoint(path, nel, ndof)
            warm = load_warm_start(path)
        except CorruptCheckpointError as exc:
            if log:
                log(f"{exc}; falling back to an earlier checkpoint")
            path.replace(path.with_name(path.name + ".corrupt"))
            continue
        return path, state, warm
    raise InputError(f"{run_dir}: no usable checkpoint to resume from (none, or all damaged); "
                     f"run again with --overwrite")


def last_checkpoint(run_dir: Path) -> Path | None:
    found = sorted((Path(run_dir) / "checkpoints").glob("day_[0-9][0-9][0-9].npz"))
    return found[-1] if found else None
