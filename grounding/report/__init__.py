"""TODO grounding.report."""
