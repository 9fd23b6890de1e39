"""Gaze in 3-D: head poses (markers, SLAM), the scene video, gaze rays met with the table.

The top of ``perception``: may import ``errors``, ``io``, ``geometry``, ``fixations`` and
``recordings``.
"""
