"""Many runs: the paper's planner comparison, the robot catalogue and sweeps of line designs.
"""
