"""Reading PDDL.

The domain and problem, the roles file that marks each action's object and location, STRIPS
grounding.

The bottom of glide_plan: it imports only the grounding and perception layers.
"""
