"""TODO grounding.priors."""
