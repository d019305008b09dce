"""Each vehicle's defaults for the environments, in a module that imports nothing heavy (the ids are
registered from it once both tflsim and gymnasium are imported, in either order).

A vehicle missing from a table takes the fallback its user names: the vehicle's analysis path,
:data:`FALLBACK_EPISODE_STEPS`.
"""

#: Each vehicle's default path: the thesis's, or a closed one of the vehicle's size.
DEFAULT_PATHS = {
    "unicycle": "circle:radius=5",
    "car": "indy",
    "hovercraft": "ontario",
    "trailer": "sine",
}

#: Steps of an episode for learners (``spec.max_episode_steps``): 30 s at the default control period
#: of 0.01 s, half a lap of the Toronto Indy circuit for the car, 0.95 of a lap of the 5 m circle
#: for the unicycle. Longer evaluation: ``gymnasium.make(id, max_episode_steps=-1)`` and the env's own
#: ``time_limit`` (s; default 1.5 laps' time, or an open path's end).
EPISODE_STEPS = {"unicycle": 3000, "car": 3000, "hovercraft": 3000, "trailer": 3000}
FALLBACK_EPISODE_STEPS = 3000
