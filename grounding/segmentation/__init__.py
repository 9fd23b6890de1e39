"""TODO grounding.segmentation.segment_chain."""
