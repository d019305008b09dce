"""Each vehicle's defaults for the environments, in a module that imports nothing heavy (the ids are
registered from it at ``import tflsim``).

A vehicle missing from a table takes the fallback its user names: the vehicle's analysis path, its
input limit ``u_max``, :data:`FALLBACK_EPISODE_STEPS`.
"""

#: Each vehicle's default path: the thesis's, or a closed one of the vehicle's size.
DEFAULT_PATHS = {
    "unicycle": "circle:radius=5",
    "car": "indy",
    "hovercraft": "ontario",
    "trailer": "sine",
}

#: Steps of an episode for learners (``spec.max_episode_steps``): 30 s at the default control period
#: of 0.01 s, half a lap of the Toronto Indy circuit for the car, a lap of the 5 m circle for the
#: unicycle. Longer evaluation: ``gymnasium.make(id, max_episode_steps=-1)`` and the env's own
#: ``time_limit`` (s; default 1.5 laps' time, or an open path's end).
EPISODE_STEPS = {"unicycle": 3000, "car": 3000, "hovercraft": 3000, "trailer": 3000}
FALLBACK_EPISODE_STEPS = 3000

#: The input a normalised action of 1 means, in the vehicle's input unit (rad/s; the hovercraft's
#: N m), capped at the vehicle's ``u_max`` (5 for all four, an actuator bound no controller here
#: reaches on its paths). About 1.4-2x the largest input TFL commands from the env's random starts
#: (1 m off the path, 0.1 rad off its heading; five seeds: unicycle 1.05, car 2.05, hovercraft 0.72,
#: trailer 2.96), so the comparison's controllers act unclipped while a random action stays within
#: what the vehicle's own feedback needs (``tests/test_env.py`` checks TFL against these).
ACTION_LIMITS = {"unicycle": 2.0, "car": 3.0, "hovercraft": 1.5, "trailer": 4.0}
