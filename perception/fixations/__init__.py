"""TODO perception.fixations.program."""
