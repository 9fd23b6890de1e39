"""TODO glide_plan.pddl.reader."""
