"""The file helpers in one import: checked input reads, atomic outputs, one commit per command.

Each lives in the module of its job, and may be imported from there or from here:

* :mod:`perception.io.input_files`: a regular file only, within a size limit
  (``MAX_*_BYTES``), as bytes or UTF-8 text (:func:`check_input_file`,
  :func:`read_input_bytes`, :func:`read_input_text`);
* :mod:`perception.io.json_toml`: JSON and TOML with finite numbers and bounded
  nesting, pydantic models read from JSON, JSON written valid (:func:`load_json`,
  :func:`load_toml`, :func:`read_json_model`, :func:`validation_message`,
  :func:`dumps_json`);
* :mod:`perception.io.output_files`: a file through a locked temporary and a rename,
  a folder as a unit (:func:`atomic_write_bytes`, :func:`atomic_write_text`,
  :func:`staged_folder`);
* :mod:`perception.io.transaction`: a command's outputs committed together, or none
  (:func:`output_transaction`), several through :mod:`perception.io.commit_journal`;
* :mod:`perception.io.leftovers`: what a killed run left, finished or removed
  (:func:`recover_commits`, :func:`clean_stale_temporaries`), its temporaries told
  from a live writer's by their lock (:mod:`perception.io.temp_locks`).
"""

from __future__ import annotations

from perception.io.input_files import (
    MAX_CSV_BYTES,
    MAX_JSON_BYTES,
    MAX_PDDL_BYTES,
    MAX_TOML_BYTES,
    check_input_file,
    read_input_bytes,
    read_input_text,
)
from perception.io.json_toml import (
    MAX_NESTING,
    dumps_json,
    load_json,
    load_toml,
    read_json_model,
    validation_message,
)
from perception.io.leftovers import clean_stale_temporaries, recover_commits
from perception.io.output_files import atomic_write_bytes, atomic_write_text, staged_folder
from perception.io.temp_locks import FRESH_S
from perception.io.transaction import note_input, output_transaction

__all__ = [
    "FRESH_S",
    "MAX_CSV_BYTES",
    "MAX_JSON_BYTES",
    "MAX_NESTING",
    "MAX_PDDL_BYTES",
    "MAX_TOML_BYTES",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_input_file",
    "clean_stale_temporaries",
    "dumps_json",
    "load_json",
    "load_toml",
    "note_input",
    "output_transaction",
    "read_input_bytes",
    "read_input_text",
    "read_json_model",
    "recover_commits",
    "staged_folder",
    "validation_message",
]
