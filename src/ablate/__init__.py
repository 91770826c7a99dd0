"""ablate: reproduce, ablate and extend learned normal estimation on point clouds."""

__version__ = "0.1.0"
