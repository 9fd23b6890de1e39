"""Publish the repository's CHANGELOG.md as the site's "Changes" page.

Links into ``docs/`` (right from the repository's root) are made relative to the site.
"""

from __future__ import annotations

from pathlib import Path

import mkdocs_gen_files

ROOT = Path(__file__).resolve().parents[2]

with mkdocs_gen_files.open("changelog.md", "w") as page:
    page.write((ROOT / "CHANGELOG.md").read_text(encoding="utf-8").replace("](docs/", "]("))
