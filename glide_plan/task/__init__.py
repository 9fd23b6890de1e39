"""TODO glide_plan.task.loading."""
