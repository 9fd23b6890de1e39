"""Instance learning: a grounded plan and scene images to appearances, their file, figure and names.

It may import glide_plan.pddl, planning, task and execution, and the layers below.
"""
