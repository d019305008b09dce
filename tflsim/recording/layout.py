"""The layout of tflsim's Rerun ``.rrd`` recordings, shared by the writer and the reader.

Entity paths (``sim_time`` is the timeline):

==========================  ======================================================
``world``                   ground-plane frame, z up (static)
``world/path``              the path, static
``world/vehicle``           top-view outline of every vehicle geom (pose rate)
``world/trail/<k>``         the output point's trail, in segments (pose rate)
``world/output``            the output point now (pose rate)
``plots/cross_track_error`` signed cross-track error, m (every control step)
``plots/input``             u, the vehicle's input unit
``plots/speed``             output point speed, m/s
``plots/heading_error``     rad
``plots/transverse``        xi_1 .. xi_r of TFL laws
``plots/solve_time``        wall time of each optimisation of the controller, ms (MPC)
``data/columns``            every other series of the result (names in the properties)
``data/solves``             the controller's optimisations: time s, wall time s, failed (MPC)
==========================  ======================================================
"""

#: Bumped when the layout changes; :func:`tflsim.recording.reader.read_recording` refuses other versions.
FORMAT_VERSION = 2  # 2: times packed as float64 in data/columns
APPLICATION_ID = "tflsim"
TIMELINE = "sim_time"
#: Result field -> plotted entity.
PLOTS = {
    "errors": "plots/cross_track_error",
    "inputs": "plots/input",
    "speeds": "plots/speed",
    "heading_errors": "plots/heading_error",
}
TRANSVERSE = "plots/transverse"
COLUMNS = "data/columns"
SOLVE_TIME = "plots/solve_time"
#: :attr:`tflsim.sim.result.Result.solves`, three scalars a solve (only where the controller solves).
SOLVES = "data/solves"
#: Result fields (1-D) packed into :data:`COLUMNS`, before the state and output point.
PACKED = ("times", "progress", "path_s", "max_slip", "saturated", "singular")  # times: the timeline keeps ns
