"""TODO glide_plan.execution."""
