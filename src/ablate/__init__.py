"""ablate: reproduce, ablate and extend learned normal estimation on point clouds.

Importing it changes nothing global; the ``ablate`` command (ablate.cli) sets what a run needs.
"""

__version__ = "0.1.0"
