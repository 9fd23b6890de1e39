"""TODO grounding.demos."""
