"""The ``glide`` command line: its group with lazy command loading, option limits, flags.

It parses options and prints results only; it may import every layer (``glide_plan``,
``grounding``, ``perception``) and typer's public API.
"""
