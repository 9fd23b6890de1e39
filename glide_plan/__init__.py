"""PDDL tasks, the enumerating planner, the executor and the ``glide`` CLI (top layer)."""

import logging

logging.getLogger(__name__).addHandler(logging.NullHandler())

__version__ = "0.1.0"
