"""Fixation programs.

The file format, labels, fixation detection, agreement, head motion and IMU data.

It may import perception's errors, io and geometry.
"""
