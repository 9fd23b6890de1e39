"""Images to appearances: colour classes, the table background, cube fits, instance learning.

May import ``perception.errors``, ``perception.io`` and ``perception.geometry``, nothing above.
"""
