"""Exports of a grounded plan for other tools: ROS 2 messages and the rosbag2 folder they fill.

It may import glide_plan.errors and execution (targets, poses, palette), the grounding and
perception layers, and rosbags (lazily: the ``ros`` extra).
"""
