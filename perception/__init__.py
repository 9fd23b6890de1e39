"""Sensors to fixation programs and images to appearances (the bottom layer)."""

import logging

logging.getLogger(__name__).addHandler(logging.NullHandler())
