"""Gaze in 3D: tags (markers), scene video, head pose, SLAM poses, and gaze rays onto the table.

It may import perception's errors, io, geometry, fixations and recordings.
"""
