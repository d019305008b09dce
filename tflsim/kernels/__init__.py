"""The closed loop compiled (numba): the loop and the environments' step as templates, the
generated per-vehicle modules, their drivers, argument packing and MuJoCo's C step."""
