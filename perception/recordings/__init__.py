"""TODO perception.recordings."""
