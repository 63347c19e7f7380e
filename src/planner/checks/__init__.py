"""The checks behind :func:`planner.check.check_plan`, one module per concern.

These modules share no code with the planner's constraint, IK or timing code: they
re-derive everything from the plan file and the URDF it names, so that a bug in the
planner cannot hide itself in its own verification.
"""
