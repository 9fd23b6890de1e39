"""TODO glide_plan.cli.app."""
