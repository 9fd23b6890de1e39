"""TODO perception.geometry."""
