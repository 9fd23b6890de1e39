"""Reading and writing files safely.

Size limits, JSON/TOML loading, atomic outputs and their journal, validation.

The bottom of perception: it imports only perception.errors.
"""
