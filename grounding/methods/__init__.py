"""TODO grounding.methods.registry."""
