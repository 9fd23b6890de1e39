"""TODO grounding.posterior."""
