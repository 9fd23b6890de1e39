"""The ``glide`` command line: its group, option limits, shared pieces and command modules.

May import every layer (``glide_plan``, ``grounding``, ``perception``) and typer's public API.
"""
