"""cgfem: cartilage growth finite element model of explants in a steady-state permeation bioreactor."""

__version__ = "0.1.0"
