"""The mathematics of compliant-ds: dynamical systems, learning and inverse kinematics.

Pure numpy/scipy/proxsuite. Nothing here imports MuJoCo or viser.
"""
