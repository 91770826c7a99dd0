"""ablate: reproduce, ablate and extend learned normal estimation on point clouds."""

import os

# OpenMP workers that sleep rather than spin while waiting. On a small CPU machine with any other
# load (a second run, a test suite) spinning workers steal the cores doing the work: measured on
# 2 cores, a smoke run took 68 s instead of 8.5 s. Must be set before torch loads OpenMP; an
# explicit setting by the user wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"
