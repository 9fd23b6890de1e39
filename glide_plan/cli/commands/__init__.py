"""One module per ``glide`` command: plans, ground, simulate, evaluate, fit, learn, execute, import.

Each parses its options, calls one job or API function and writes; it may import
``glide_plan.cli``'s shared pieces, the API of every layer, and typer's public API.
"""
