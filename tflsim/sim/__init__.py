"""The simulator's core: the closed loop's rules, the Python reference loop (:class:`Rollout`), its
rows and results, disturbances, the ideal model's integrator and the metrics."""
