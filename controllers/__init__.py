"""Path-following controllers: TFL derived with sympy, feasibility checks, baselines.

Empty until the controllers issue lands; nothing here is presented as working.
"""
