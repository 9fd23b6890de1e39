"""Fixations: the fixation program (table-frame points in time), detectors, labels, agreement.

May import ``perception.errors``, ``perception.io`` and ``perception.geometry``.
"""
