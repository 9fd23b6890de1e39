"""Fixation program x plan set -> grounded plan (the middle layer).

It never imports ``glide_plan``: what it needs of a plan set is the protocol in
:mod:`grounding.model.plan_protocol`. Its subpackages import one way, each only the
ones before it (and ``perception``)::

    errors <- model <- segmentation <- posterior <- priors <- methods <- demos <- report
"""

import logging

logging.getLogger(__name__).addHandler(logging.NullHandler())
