"""Resource estimate of a run before anything is built or written: nodes, dofs, nonzeros, memory.

Pure Python (no numpy), so ``cgfem validate`` stays instant. Used by ``cgfem validate`` (prints
the estimate) and by ``cgfem run`` / ``postgrow`` / ``design`` before the output folder is created
(refuses a run that does not fit, exit 2).

The counts, the per-element layout and the measured constants of each discretisation (memory of
the loaded libraries, the fill of the sparse LU factors) are the discretisation's own
(`cgfem.fem.sizes`, also without numpy). Memory = interpreter and libraries + per-element arrays
(kinematics, tangents, element blocks, the scatter tables of every boundary-condition set and the
transient arrays of building one) + sparse matrices + the sparse LU factors; the whole estimate was
compared with the peak RSS of measured runs (CHANGELOG.md, "Resource estimate").

Available memory: ``CGFEM_MEMORY_AVAILABLE`` (e.g. ``2GiB``, ``500MiB``, or bytes) if set, else
``MemAvailable`` of /proc/meminfo, else unknown (no check).

>>> e = estimate_counts("axisymmetric", n_radial=26, n_thickness=12)
>>> e["nodes"], e["elements"]
(351, 312)
>>> parse_size("1.5GiB") == 1.5 * 2**30
True
"""

from __future__ import annotations

import importlib.util
import os
import re
from dataclasses import dataclass

from cgfem.errors import ConfigError
from cgfem.fem.sizes import counts, size_model

__all__ = ["ENV_AVAILABLE", "Estimate", "available_memory", "check_resources", "estimate",
           "estimate_counts", "parse_size"]

ENV_AVAILABLE = "CGFEM_MEMORY_AVAILABLE"
GIB = 2.0 ** 30

# --------------------------------------------------------------------------- calibration
#: boundary-condition sets whose scatter tables live at once (precompression/growth, permeation,
#: pressure control, CC transfer, free swelling)
N_DOFMAPS = 5
#: bytes per factor nonzero (values + indices + the solvers' work space)
FACTOR_BYTES_PER_NNZ = {"pardiso": 13.0, "superlu": 13.0}
#: bytes per matrix nonzero over all sets: int32 indices of every set, two live value arrays,
#: the CSC copy SuperLU takes
MATRIX_BYTES_PER_NNZ = 4.0 * N_DOFMAPS + 2 * 8.0 + 12.0
#: the postgrowth experiments keep the transferred, compressed and released states, their
#: boundary-condition sets and the released specimen's fields: the paper run's peak grows by 30 %
POSTGROWTH_FACTOR = 1.3


def _element_bytes(kind: str) -> float:
    """Bytes per element of the arrays a run keeps or builds per element (float64, int64)."""
    lay = size_model(kind).layout
    nqp, nen, nde = lay.nqp, lay.nodes_per_element, lay.dofs_per_element
    kinematics = 3 * nqp * 9 * 8             # F, P, and F of the growth state per quadrature point
    tangent = nqp * 81 * 8                   # the 6-index tangent A (nel, nqp, 3, 3, 3, 3)
    blocks = nde * nde * 8 + nde * 8         # element tangents Ke and residuals Re
    bases = nqp * nen * 3 * 8 + nen * 3 * 8 + nqp * 8 + nen * 9 * 8 + nde * 8 + nen * 8
    growth = 6 * nqp * 9 * 8                 # growth tensors and their copies of the day
    scatter = N_DOFMAPS * nde * nde * 8      # pos_e of every boundary-condition set
    build = 7 * nde * nde * 8                # keys, masks, sort and inverse while building one set
    return kinematics + tangent + blocks + bases + growth + scatter + build


def estimate_counts(kind: str, n_radial: int, n_thickness: int) -> dict:
    """Exact element and node counts, and the dofs and nonzeros of the permeation system
    (`cgfem.fem.sizes.counts`)."""
    return counts(kind, n_radial, n_thickness)


@dataclass(frozen=True)
class Estimate:
    """Sizes and memory of a run (bytes)."""

    kind: str
    solver: str
    elements: int
    nodes: int
    dofs: int
    free_dofs: int
    nonzeros: int
    factor_nonzeros: float
    base_bytes: float
    element_bytes: float
    matrix_bytes: float
    factor_bytes: float

    @property
    def total_bytes(self) -> float:
        return self.base_bytes + self.element_bytes + self.matrix_bytes + self.factor_bytes

    def lines(self) -> list[str]:
        """Human-readable lines (``cgfem validate`` prints them as YAML comments)."""
        g = _gib
        return [
            f"{self.kind} mesh: {_count(self.elements)} elements, {_count(self.nodes)} nodes, "
            f"{_count(self.dofs)} dofs ({_count(self.free_dofs)} free in permeation), "
            f"{_count(self.nonzeros)} matrix nonzeros",
            f"memory: about {g(self.total_bytes)} = {g(self.base_bytes)} libraries + "
            f"{g(self.element_bytes)} per-element arrays + {g(self.matrix_bytes)} sparse matrices + "
            f"{g(self.factor_bytes)} {self.solver} factors ({_count(self.factor_nonzeros)} nonzeros)",
        ]


def _count(n: float) -> str:
    """4600000000 -> '4.6e9'; small counts in full."""
    if n < 1e5:
        return str(int(n))
    try:
        mant, exp = f"{float(n):.2g}".split("e")
    except OverflowError:
        return f"1e{len(str(int(n))) - 1}"
    if mant == "inf":
        return "inf"
    return f"{mant}e{int(exp)}"


def _gib(b: float) -> str:
    if b == float("inf"):
        return "> 1e300 bytes"
    gib = b / GIB
    if gib >= 1e5:
        return f"{_count(gib)} GiB"
    if gib >= 10:
        return f"{gib:.0f} GiB"
    if gib >= 0.1:
        return f"{gib:.1f} GiB"
    return f"{b / 2**20:.0f} MiB"


def _solver_name(linear: str) -> str:
    if linear != "auto":
        return linear
    # no import here: loading pypardiso loads MKL (validate must stay instant)
    return "pardiso" if importlib.util.find_spec("pypardiso") is not None else "superlu"


def estimate(cfg) -> Estimate:
    """The resource estimate of a validated config."""
    kind, solver = cfg.mesh.kind, _solver_name(cfg.solver.linear)
    c = estimate_counts(kind, cfg.mesh.n_radial, cfg.mesh.n_thickness)
    sm = size_model(kind)
    a, b = sm.fill[solver]
    try:
        factor_nnz = a * float(c["free_dofs"]) ** b
        scale = POSTGROWTH_FACTOR if cfg.postgrowth.days else 1.0
        sizes = (scale * c["elements"] * _element_bytes(kind), scale * c["nonzeros"] * MATRIX_BYTES_PER_NNZ,
                 scale * factor_nnz * FACTOR_BYTES_PER_NNZ[solver])
    except OverflowError:            # a mesh beyond any machine: float range exceeded
        factor_nnz, sizes = float("inf"), (float("inf"),) * 3
    return Estimate(kind, solver, c["elements"], c["nodes"], c["dofs"], c["free_dofs"], c["nonzeros"],
                    factor_nnz, sm.base_bytes, *sizes)


_UNITS = {"": 1, "b": 1, "k": 2**10, "kb": 10**3, "kib": 2**10, "m": 2**20, "mb": 10**6, "mib": 2**20,
          "g": 2**30, "gb": 10**9, "gib": 2**30, "t": 2**40, "tb": 10**12, "tib": 2**40}


def parse_size(text: str) -> float:
    """'2GiB', '500 MiB', '1.5g', '123456' -> bytes; ValueError otherwise."""
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*([A-Za-z]*)\s*", str(text))
    if not m or m.group(2).lower() not in _UNITS:
        raise ValueError(f"expected a size such as 2GiB, 500MiB or a number of bytes, got {text!r}")
    return float(m.group(1)) * _UNITS[m.group(2).lower()]


def available_memory() -> float | None:
    """Bytes available to a new run: $CGFEM_MEMORY_AVAILABLE, /proc/meminfo MemAvailable, or None."""
    override = os.environ.get(ENV_AVAILABLE)
    if override:
        try:
            return parse_size(override)
        except ValueError as exc:
            raise ConfigError(f"{ENV_AVAILABLE}: {exc}") from None
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def check_resources(cfg) -> Estimate:
    """The estimate of `cfg`; ConfigError (exit 2) naming ``mesh`` if it does not fit in memory."""
    est = estimate(cfg)
    avail = available_memory()
    if avail is not None and est.total_bytes > avail:
        raise ConfigError(
            f"mesh: the {_count(est.elements)}-element {est.kind} mesh needs about {_gib(est.total_bytes)} "
            f"({_count(est.free_dofs)} dofs, "
            f"{est.solver} factors {_gib(est.factor_bytes)}); this machine has {_gib(avail)} available "
            f"(reduce mesh.n_radial or mesh.n_thickness, or use mesh.kind: axisymmetric)")
    return est
