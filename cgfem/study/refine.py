"""`refine_on_capacity`: a study case stopped by a mesh verdict runs again where the mesh carries it.

A permeation day can stop with the verdict `mesh` (:class:`cgfem.errors.MeshLimitError`, reason
``day <d>: mesh: this mesh carries at most ... um/s but the specimen carries ... um/s (converged);
mesh.n_thickness = N represents it``; cgfem/protocol/capacity.py): the specimen has a steady state
that this mesh cannot represent. Without ``refine_on_capacity`` the case is a `failed` row with
that reason. With it, the case runs again from day 0 with ``mesh.n_thickness = N`` (the smallest
refinement whose confined column carries the velocity with a margin; a multiple of
``postgrowth.n_slices`` since the mesh's is), and again if the finer mesh meets the same verdict on
a later day (growth on the finer mesh differs), at most `MAX_RERUNS` times; the row records the
resolution of the evaluation it reports (``mesh_n_thickness`` in study.csv and case.json).
"""

from __future__ import annotations

from cgfem.errors import MeshLimitError

__all__ = ["MAX_RERUNS", "evaluate_refined", "with_n_thickness"]

MAX_RERUNS = 3


def with_n_thickness(cfg, n: int):
    """The validated config `cfg` with mesh.n_thickness = n."""
    from cgfem.config import load_config_dict

    data = cfg.model_dump(mode="json")
    data["mesh"]["n_thickness"] = int(n)
    return load_config_dict(data)


def evaluate_refined(cfg, evaluate, refine: bool, on_rerun=None):
    """(evaluation, config) of `evaluate(cfg)`, rerun with the named mesh.n_thickness while the
    evaluation stopped with a mesh verdict and `refine` is set (`on_rerun(cfg)` before each rerun,
    e.g. to clear a run folder). The config returned is the one of the evaluation returned."""
    r = evaluate(cfg)
    for _ in range(MAX_RERUNS if refine else 0):
        err = getattr(r, "error", None)
        n = getattr(err, "n_thickness", None) if isinstance(err, MeshLimitError) else None
        if n is None or n <= cfg.mesh.n_thickness:
            break
        cfg = with_n_thickness(cfg, n)
        if on_rerun is not None:
            on_rerun(cfg)
        r = evaluate(cfg)
    return r, cfg
