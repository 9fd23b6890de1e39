"""Appearance from camera images.

Colour classes and names, crops, static cameras, scene frames, instance learning.

It may import perception's errors, io and geometry.
"""
