"""Post-processing of solved states: pure functions of arrays (no solver, no files).

`cgfem.post.measures`: what the postgrowth experiments report (paper Sec. 2.6) — secant aggregate
modulus, re-referenced permeability coefficients, slice strains, free-swelling height, diameter and
edge lift, slice masses and wet weights.
"""
