"""Mesh-converged flux capacity and the verdicts of a permeation day without a steady state.

The flux capacity of a specimen (the largest steady inflow it carries, found by the
pressure-controlled continuation) depends on the resolution through the thickness: at 0.5 um/s the
drain-side layer of a soft or impermeable disk compacts to a fraction of its thickness, and a
coarse mesh under-represents that layer (its capacity is 30-50 % low at 12 layers for such disks;
docs/theory.md, "Flux capacity and the mesh"). A verdict about the specimen needs the specimen's
capacity, so the capacity is recomputed on refined confined columns (`Column.refined`: every layer
of the mesh cut into m = 2, 4, 8, ... sublayers with the layer's growth state; on day 0 this is the
exact refinement of the mesh) until two successive refinements agree to `CAPACITY_RTOL`. Then

* capacity of this mesh >= target: a steady state exists on this mesh (the solver failed);
* this mesh's capacity < target <= converged capacity: the mesh cannot represent the specimen's
  steady state: `MeshLimitError` (a verdict `mesh`) naming the `mesh.n_thickness` that does (the
  smallest refinement whose column carries the target with `MARGIN` to spare);
* converged capacity < target: no steady state exists (the `no_steady_state` verdict).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cgfem.errors import MeshLimitError, NumericalError

__all__ = ["CAPACITY_RTOL", "MARGIN", "CapacityConvergence", "capacity_convergence",
           "steady_state_verdict"]

#: two successive refinements (m and 2 m sublayers per layer) agree to this relative difference
CAPACITY_RTOL = 0.005
#: the resolution a mesh verdict names carries the target flux with this relative margin
MARGIN = 0.01
#: the finest refined column has at most this many layers
MAX_LAYERS = 1536


@dataclass
class CapacityConvergence:
    """Capacities (mm/s) of the refined columns of one specimen state, coarsest (this mesh) first."""

    n_thickness: int                       # layers of the mesh
    levels: list = field(default_factory=list)   # (m, layers, capacity mm/s, pressure at max MPa)
    rtol: float = CAPACITY_RTOL
    scale: float = 1.0                     # mesh capacity / column capacity (1: the column is exact)

    @property
    def mesh(self) -> float:
        return self.levels[0][2] * self.scale

    @property
    def converged(self) -> float:
        """The capacity of the finest column (the specimen's, to `rtol` when `is_converged`)."""
        return self.levels[-1][2] * self.scale

    @property
    def layers(self) -> int:
        return self.levels[-1][1]

    @property
    def change(self) -> float:
        """Relative difference of the two finest levels."""
        if len(self.levels) < 2:
            return math.inf
        a, b = self.levels[-2][2], self.levels[-1][2]
        return abs(b - a) / max(abs(b), 1e-300)

    @property
    def is_converged(self) -> bool:
        return self.change <= self.rtol

    def n_thickness_for(self, v: float, margin: float = MARGIN) -> int | None:
        """The smallest computed `mesh.n_thickness` whose column carries v (1 + margin), else the
        smallest that carries v; None if none does."""
        for need in (v * (1.0 + margin), v):
            for m, layers, cap, _ in self.levels:
                if cap * self.scale >= need:
                    return layers
        return None

    def describe(self) -> str:
        if self.is_converged:
            return (f"converged: {self.levels[-2][1]} and {self.layers} layers agree to "
                    f"{self.rtol:.1%}")
        return f"not converged: {self.change:.2%} between {self.levels[-2][1]} and {self.layers} layers"


def _peak(col, uz, v_scale):
    mx, P, *_ = col.pressure_trace(uz, math.inf, v_scale=v_scale)
    return mx, P


def capacity_convergence(column, uz_drained, v_scale: float, rtol: float = CAPACITY_RTOL,
                         max_layers: int = MAX_LAYERS, target: float | None = None,
                         margin: float = MARGIN) -> CapacityConvergence:
    """Flux capacities of `column` and of its refinements m = 2, 4, 8, ... from the drained state
    u_z `uz_drained` (same platen), until two successive ones agree to `rtol` (at least m = 8, at
    most `max_layers` layers). With `target`, refinement also goes on (to `max_layers`) until a
    level carries target (1 + margin), when the converged capacity reaches the target."""
    n = column.n
    out = CapacityConvergence(n, rtol=rtol)
    m = 1
    while True:
        col = column if m == 1 else column.refined(m)
        (uz,) = column.on_planes(col, uz_drained)
        drained = col.drained(uz, top=float(uz[-1]))
        if drained is None:
            break
        cap, P = _peak(col, drained[0], v_scale)
        out.levels.append((m, n * m, cap, P))
        done = len(out.levels) >= 4 and out.is_converged
        if done and target is not None and out.converged >= target:
            done = any(c >= target * (1.0 + margin) for _, _, c, _ in out.levels)
        if done or n * m * 2 > max_layers:
            break
        m *= 2
    return out


def steady_state_verdict(sp, gs, x_drained, v: float, mesh_capacity: float, pressure_at_max: float,
                         reason: str, reached: float, column=None) -> NumericalError:
    """The error that ends a permeation day whose flux continuation stalled below the target v
    (mm/s) when this mesh carries at most `mesh_capacity` < v (from the pressure-controlled
    continuation, at `pressure_at_max` MPa, stopped for `reason`; flux continuation reached
    `reached` mm/s): `MeshLimitError` when the converged capacity reaches v, the no-steady-state
    error otherwise. `column`: the specimen's exact column (else the column of layer means of
    `gs` scales the mesh capacity)."""
    from cgfem.protocol.predictor import make_column

    conv = None
    col = column if column is not None else make_column(sp, gs)
    if col is not None:
        uz, _ = col.restrict(x_drained)
        try:
            conv = capacity_convergence(col, uz, v, target=v)
        except (ValueError, FloatingPointError):
            conv = None
        if conv is not None and conv.levels and conv.levels[0][2] > 0.0:
            conv.scale = mesh_capacity / conv.levels[0][2] if not col.exact else 1.0
        else:
            conv = None
    um = 1e3
    if conv is not None and len(conv.levels) > 1 and conv.converged >= v:
        n_new = conv.n_thickness_for(v)
        return MeshLimitError(
            f"this mesh carries at most {mesh_capacity * um:.4g} um/s but the specimen carries "
            f"{conv.converged * um:.4g} um/s (converged{'' if col.exact else ', estimated from the column of layer means'}); "
            f"mesh.n_thickness = {n_new} represents it", n_thickness=n_new,
            capacity_mesh=mesh_capacity, capacity_converged=conv.converged, target=v)
    if conv is not None and len(conv.levels) > 1:
        spec = (f"{conv.converged * um:.4g} um/s ({conv.describe()}; this mesh: "
                f"{mesh_capacity * um:.4g} um/s at a pressure drop of {pressure_at_max:.3g} MPa; "
                f"{reason})")
    else:
        spec = (f"{mesh_capacity * um:.4g} um/s (at a pressure drop of {pressure_at_max:.3g} MPa; "
                f"{reason})")
    return NumericalError(
        f"no steady state exists at {v * um:.4g} um/s: the largest steady flux this specimen "
        f"carries is {spec}; flux continuation reached {reached * um:.4g} um/s", step="permeation")
