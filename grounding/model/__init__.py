"""TODO grounding.model."""
