"""The generative model: parameters, likelihood, instances, the plan-set protocol, preparation.

May import perception and grounding.errors only.
"""
