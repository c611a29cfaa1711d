"""`cgfem plan`: the optimal design of a growth-duration experiment (which harvest days, how many disks).

* :mod:`cgfem.plan.spec`: the plan file (strict schema, one-line errors, nothing written);
* :mod:`cgfem.plan.jacobian`: finite-difference Jacobians of the measures on every candidate day,
  the model runs on the Dask workers of `cgfem study`;
* :mod:`cgfem.plan.design`: Fisher information, D / A / se criteria, identifiability, the optimal
  integer allocation (enumeration, or continuous optimum + rounding + exchange) — pure numpy;
* :mod:`cgfem.plan.compute`: the optimal and baseline designs from the Jacobians;
* :mod:`cgfem.plan.outputs`: plan.csv, plan.json, plan.png.

Method and example: docs/guide-plan.md.
"""
