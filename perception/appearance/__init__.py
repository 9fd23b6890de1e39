"""TODO perception.appearance.crops."""
