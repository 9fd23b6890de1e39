"""TODO glide_plan.planning."""
