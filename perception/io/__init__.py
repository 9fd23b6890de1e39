"""TODO perception.io."""
