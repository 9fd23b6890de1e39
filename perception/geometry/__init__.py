"""Geometry of the scene: camera models, the table's outline, rays cast onto the table plane.

May import ``perception.errors`` and ``perception.io`` only.
"""
