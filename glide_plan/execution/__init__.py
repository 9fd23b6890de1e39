"""From a grounded plan to a robot: pick/place targets, poses, colours, and the backends.

It may import glide_plan.pddl, planning and task, and the grounding and perception layers.
"""
