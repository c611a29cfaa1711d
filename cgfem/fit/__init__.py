"""`cgfem fit`: least-squares calibration of numeric config keys to measured data.

Data (`DATA.csv`, one row per measurement, replicates allowed): ``day, measure, slice, value, sd``.
`measure` is an output column: of ``tables/slices.csv`` when `slice` names a slice (S/M/D or
total), of ``tables/release.csv`` or ``tables/daily.csv`` when `slice` is empty. Every model
evaluation is `cgfem.evaluate(cfg)`: the protocol `cgfem run` runs, in memory (no file written,
quiet), with postgrowth on the data's days, its values read from the tables at full precision, so
the fit sees exactly what `cgfem run` computes.

Estimation: weighted residuals r_i = (model_i - value_i) / sd_i, minimised by
`scipy.optimize.least_squares` (trust-region reflective) inside the schema bounds of each key
(ge/gt/le/lt of the pydantic field; the finite-difference steps stay inside them as well).
Jacobian: forward differences with the relative step `REL_STEP` = 1e-3 of max(|x|, typical
scale): the model's outputs are smooth in the rates apart from the on/off trigger, carry a
numerical noise of ~1e-10 relative or less (Newton tolerance), so the
difference error ~1e-10/1e-3 = 1e-7 and the truncation error ~1e-3 relative are both far below
the statistical uncertainty, and a step of 1e-3 is small enough not to toggle trigger rows.
Standard errors: Cov = (J^T J)^-1 (the sd are taken as known); the reduced chi-square
chi2 / (m - p) is reported alongside and `standard_error_scaled` = SE sqrt(chi2_red) for data whose
sd is only relative. Identifiability: singular values of the Jacobian scaled by the parameters'
typical sizes; a zero column (the model does not depend on the key) fixes the key at its starting
value before the fit; singular values below `NULL_TOL` x the largest at the optimum name the
parameter combinations the data cannot determine (their SEs are infinite).

Pilot experiments (PILOT.csv: specimen, day, measure, slice, value; recognised by the specimen
column): :mod:`cgfem.fit.pilot`; the targets are the specimen means with sd = between-specimen
SD / sqrt(n).

Modules: :mod:`cgfem.fit.data` (DATA.csv), :mod:`cgfem.fit.pilot` (PILOT.csv),
:mod:`cgfem.fit.objective` (the model at a parameter vector, its Jacobian, the parameter keys and bounds), :mod:`cgfem.fit.solve` (`fit()`, `FitResult`,
identifiability), :mod:`cgfem.fit.outputs` (the files and the figure).
"""

from cgfem.fit.data import DATA_COLUMNS, Measurement, load_data, measures
from cgfem.fit.objective import REL_STEP, Model, check_params, jacobian, param_bounds
from cgfem.fit.outputs import fitted_config, measure_label, model_curves, plot_fit, write_outputs
from cgfem.fit.pilot import PILOT_COLUMNS, Pilot, is_pilot_file, load_pilot
from cgfem.fit.solve import NULL_TOL, FitResult, fit

__all__ = ["DATA_COLUMNS", "NULL_TOL", "PILOT_COLUMNS", "REL_STEP", "FitResult", "Measurement", "Model", "Pilot",
           "check_params", "fit", "fitted_config", "is_pilot_file", "jacobian", "load_data", "load_pilot",
           "measure_label", "measures", "model_curves", "param_bounds", "plot_fit", "write_outputs"]
