"""TODO glide_plan.learning."""
