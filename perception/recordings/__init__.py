"""Recordings from eye trackers.

Each vendor's files (Neon, Pupil Core, Tobii, Tobii Pro Lab, GAIPAT) to a demo.

It may import perception's errors, io, geometry and fixations.
"""
