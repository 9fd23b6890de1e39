"""Geometry of the scene: cameras, the table outline and ray casting onto it.

It may import perception's errors and io.
"""
