"""One module per ``glide`` command: parse its options, call one API function, write.

May import ``glide_plan.cli``'s shared pieces, the API of every layer, and typer's public API.
"""
