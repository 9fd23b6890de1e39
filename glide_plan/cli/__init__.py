"""The ``glide`` command line: the app, lazy command loading, shared options, flags.

It parses options and prints results only; it may import every other part of glide_plan.
"""
