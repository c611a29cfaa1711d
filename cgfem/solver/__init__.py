"""Linear solvers, Newton iteration and load stepping."""
