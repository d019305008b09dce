"""What a user runs: :func:`simulate` (one vehicle, the Python loop or the compiled one),
fleets of vehicles, and the MuJoCo-against-ideal comparison."""
