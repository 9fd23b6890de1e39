"""Files in and out: checked reads, JSON and TOML, atomic writes, one commit per command.

The bottom of ``perception``: may import ``perception.errors`` only (and pydantic, lazily).
"""
