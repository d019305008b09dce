"""tflsim: a MuJoCo-backed benchmark for vehicle path following (maneuver regulation).

Layers, each depending only on those before it:
``paths`` and ``models`` (vehicle specs) -> ``controllers`` -> ``tflsim`` (simulation,
recording, environments, CLI).
"""

__version__ = "0.1.0"
