"""The domains and examples that ship with GLIDE, found in the source tree or the wheel.

In a source checkout (or an editable install) they are the top-level ``domains/`` and
``examples/`` folders; an installed wheel carries them as ``glide_plan/data/``.
``glide domains`` lists them and copies them out to edit.
"""

from __future__ import annotations

from pathlib import Path

from perception.errors import GlideError

_PACKAGE = Path(__file__).resolve().parents[1]  # glide_plan/


def bundled_folder(name: str) -> Path:
    """The bundled ``domains`` or ``examples`` folder.

    Raises:
        GlideError: neither in the wheel nor in a source tree (a broken install).
    """
    for candidate in (_PACKAGE / "data" / name, _PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise GlideError(f"the bundled {name} are missing from this installation ({_PACKAGE})")


def bundled_domains() -> dict[str, Path]:
    """Each bundled domain's name and folder (``tower``: ``.../domains/tower``)."""
    root = bundled_folder("domains")
    return {p.parent.name: p.parent for p in sorted(root.glob("*/domain.pddl"))}


def bundled_examples() -> dict[str, Path]:
    """Each bundled example demonstration's name and folder."""
    root = bundled_folder("examples")
    return {p.parent.name: p.parent for p in sorted(root.glob("*/fixations.csv"))}
