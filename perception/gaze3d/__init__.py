"""TODO perception.gaze3d."""
