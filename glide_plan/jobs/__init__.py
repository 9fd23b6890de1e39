"""TODO glide_plan.jobs."""
