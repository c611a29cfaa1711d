"""Input/output at the edges of cgfem: run folders (``rundir``); tables, VTU, figures, provenance."""
