"""The fixation model.

Its parameters, likelihoods, resampling, despiking, instances, the plan protocol.

The bottom of grounding: it imports only grounding.errors and perception.
"""
