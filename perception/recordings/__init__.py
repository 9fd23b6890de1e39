"""Eye-tracker recordings: one reader per vendor, GAIPAT trials, demo folders written from them.

May import ``perception.errors``, ``io``, ``geometry`` and ``fixations``, not ``gaze3d``.
"""
