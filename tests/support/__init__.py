"""What the tests share besides fixtures: the repository's paths, an in-process ``glide``, a scene renderer.

Imported as ``support`` (pytest puts ``tests/`` on the path, beside ``conftest.py``).
"""
