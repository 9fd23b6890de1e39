"""The plan set P_T: the enumerating search, the plan graph and trie, the time and memory budget.

It may import glide_plan.pddl and the layers below.
"""
