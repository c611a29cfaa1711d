"""Finite-element layer: element kernels, dof maps and the fixed sparse pattern, bases."""
