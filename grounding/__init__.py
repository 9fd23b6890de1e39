"""Fixation program x plan set -> grounded plan (the middle layer).

It never imports ``glide_plan``: what it needs of a plan set is the protocol in
:mod:`grounding.model.plan_protocol`.
"""

import logging

logging.getLogger(__name__).addHandler(logging.NullHandler())
