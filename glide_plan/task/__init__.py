"""A task loaded once.

Its files, PDDL, roles, object sizes, plan set, and which objects are interchangeable.

It may import glide_plan.pddl and planning and the layers below.
"""
