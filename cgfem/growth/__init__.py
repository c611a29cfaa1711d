"""Growth: triggers, the element growth routine (EGR, Eqs. 13-18) and mass bookkeeping."""
