"""One module per ``glide`` command: plans, ground, simulate, evaluate, fit, learn, execute, import.

Each parses its options and calls a job; it may import glide_plan.cli and every part below it.
"""
