"""GAIPAT trials as GLIDE demonstrations: a Duplo PDDL problem, fixations, truth.

``import_trial`` writes, for one participant's figure, the same files ``glide
simulate`` writes (``fixations.csv`` with labels, ``truth.json``, ``scene.json``) plus
``problem.pddl`` for ``domains/duplo``, so ``glide ground``, ``glide evaluate`` and
``glide fit`` work on it unchanged.

Slots: ``s<block>`` is a block's storage slot, ``d<step>`` the assembly slot of an
instructed step (``d0`` was filled by the experimenter). A slot at level k rests on
the slots of level k-1 whose footprints overlap it (one or two).

Labels (for ``glide fit`` and the boundary error): the ``window_s`` before a block's
grasp is the item segment of its pick step, the ``window_s`` before its release the
item segment of its place step; other valid samples are transitions (-1); missing or
low-confidence samples are -5.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from grounding.demos.demo_folder import (
    DemoTruth,
    Scene,
    SceneObject,
    TableModel,
    TruthSegment,
    relative_to,
    write_model,
)
from grounding.priors.known_places import PLACES_FILENAME, KnownPlace, KnownPlaces
from perception.errors import GlideError, InputFileError
from perception.fixations.labels import FixationLabel
from perception.fixations.program import write_fixations_csv
from perception.io.files import (
    atomic_write_text,
    check_input_file,
    staged_folder,
    validation_message,
)
from perception.recordings.gaipat import (
    Step,
    Trial,
    participant_quality,
    read_blocks,
    read_instructions,
    read_trial,
)

logger = logging.getLogger(__name__)

PLATE = TableModel(rect_m=(0.0, 0.0, 0.76, 0.38))
MIN_OVERLAP_M2 = 1e-5
#: Standard deviation of a known assembly slot's place (m): where gaze puts a slot
#: drawn on the slides (calibration offsets of a few cm, the stack's height seen at
#: an angle), not the slide's own precision.
SLOT_SIGMA_M = 0.03
#: The files a demo folder holds (an existing demo folder of them may be replaced).
DEMO_FILES = ("problem.pddl", "fixations.csv", "scene.json", "truth.json", PLACES_FILENAME)
#: A PDDL name: what a figure-participant problem name must be before it goes into PDDL.
PDDL_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]*")


@dataclass(frozen=True)
class ImportedTrial:
    """What one import wrote."""

    folder: Path
    participant: str
    figure: str
    steps: int
    samples_kept: int
    samples: int


def supports(steps: list[Step]) -> dict[int, list[int]]:
    """For each step, the steps whose destination slots hold its slot up.

    Raises:
        GlideError: a slot resting on more than two others (not in the domain).
    """
    out: dict[int, list[int]] = {}
    for s in steps:
        if s.destination.level == 0:
            out[s.index] = []
            continue
        below = [
            o.index
            for o in steps
            if o.destination.level == s.destination.level - 1
            and o.destination.overlap_m2(s.destination) > MIN_OVERLAP_M2
        ]
        if not below or len(below) > 2:
            raise GlideError(
                f"step {s.index}: its slot rests on {len(below)} slots (1 or 2 supported)"
            )
        out[s.index] = below
    return out


def _support(index: int, below: list[int]) -> tuple[str, str, str]:
    """For slot ``d<index>`` resting on ``below``: its init fact, place action, slots."""
    slots = " ".join(f"d{i}" for i in [index, *below])
    if not below:
        return f"(base d{index})", "place-base", slots
    if len(below) == 1:
        return f"(rests-on {slots})", "place-on", slots
    return f"(rests-on-two {slots})", "place-on-two", slots


def problem_pddl(name: str, steps: list[Step]) -> tuple[str, list[str]]:
    """The Duplo problem of a figure and its instructed plan (grounded PDDL actions)."""
    moved = [s for s in steps if s.index > 0]
    held_up = supports(steps)
    blocks = " ".join(f"b{s.block}" for s in moved)
    slots = " ".join([*(f"s{s.block}" for s in moved), *(f"d{s.index}" for s in steps)])
    init = ["(hand-empty)"]
    for s in steps:
        if s.index == 0:
            init.append(f"(filled d{s.index})")
        else:
            init += [f"(at b{s.block} s{s.block})", f"(storage s{s.block})", f"(free d{s.index})"]
            init.append(f"(destined b{s.block} d{s.index})")
        init.append(_support(s.index, held_up[s.index])[0])
    goal = [f"(at b{s.block} d{s.index})" for s in moved]
    plan = []
    for s in moved:
        plan.append(f"(pick b{s.block} s{s.block})")
        action, args = _support(s.index, held_up[s.index])[1:]
        plan.append(f"({action} b{s.block} {args})")
    text = (
        f"; GAIPAT figure '{name}': the participant's steps 1..{len(moved)}"
        " (step 0 was the experimenter's).\n"
        f"(define (problem {name})\n  (:domain duplo)\n"
        f"  (:objects {blocks} - block\n            {slots} - slot)\n"
        "  (:init\n    " + "\n    ".join(init) + ")\n"
        "  (:goal (and\n    " + "\n    ".join(goal) + ")))\n"
    )
    return text, plan


def slot_places(steps: list[Step], sigma_m: float = SLOT_SIGMA_M) -> KnownPlaces:
    """The known places of a figure's assembly slots ``d1..dn`` (from the instructions).

    Each with its stack level (the gaze drift of a stack, ``instances.level_drift_m``).

    ``d0``, filled by the experimenter, is left out: no step looks at it.
    """
    return KnownPlaces(
        places={
            f"d{s.index}": KnownPlace(
                xy_m=s.destination.centre_m, sigma_m=sigma_m, level=s.destination.level
            )
            for s in steps
            if s.index > 0
        }
    )


def _labels(
    trial: Trial, steps: list[Step], valid: np.ndarray, window_s: float
) -> tuple[np.ndarray, list[TruthSegment], list[str]]:
    labels = np.where(valid, FixationLabel.TRANSITION, FixationLabel.MISSING)
    segments: list[TruthSegment] = []
    notes = []
    moved = [s for s in steps if s.index > 0]
    for k, s in enumerate(moved):
        grasps = [t for t, e, b in trial.events if e == "grasp" and b == s.block]
        releases = [t for t, e, b in trial.events if e == "release" and b == s.block]
        if not grasps or not releases:
            notes.append(f"block {s.block} has no grasp/release events")
            continue
        grasp = grasps[-1]
        after = [t for t in releases if t >= grasp]
        release = after[0] if after else releases[-1]
        for j, end in ((2 * k, grasp), (2 * k + 1, release)):
            inside = valid & (trial.t_s >= end - window_s) & (trial.t_s <= end)
            labels[inside] = j
            segments.append(
                TruthSegment(
                    step=j,
                    item=f"b{s.block}" if j % 2 == 0 else f"d{s.index}",
                    t_start_s=end - window_s,
                    t_end_s=end,
                )
            )
    return labels, segments, notes


def import_trial(
    trial_dir: str | Path,
    setup: str | Path,
    out_dir: str | Path,
    domain: str | Path,
    min_confidence: float = 0.6,
    window_s: float = 0.8,
    place_sigma_m: float = SLOT_SIGMA_M,
) -> ImportedTrial:
    """Import one trial folder as a demonstration folder.

    Args:
        trial_dir: ``.../<participant>/<figure>/table``.
        setup: the GAIPAT ``setup`` folder.
        out_dir: the demonstration folder to write.
        domain: ``domains/duplo/domain.pddl`` (referenced from the truth file).
        min_confidence: samples whose better eye has a lower confidence are dropped.
        window_s: the labelled item window before a grasp or release (seconds).
        place_sigma_m: the standard deviation of the assembly slots' known places
            written to ``places.toml`` (m).

    Raises:
        InputFileError: a missing file, a figure without instructions, a participant
            marked ``impossible``, or no usable gaze.
    """
    try:
        return _import_trial(
            trial_dir, setup, out_dir, domain, min_confidence, window_s, place_sigma_m
        )
    except ValidationError as err:  # values a demo file cannot hold (times, positions)
        raise InputFileError(
            f"the trial does not make a valid demo: {validation_message(err)}", trial_dir
        ) from err


def _import_trial(
    trial_dir: str | Path,
    setup: str | Path,
    out_dir: str | Path,
    domain: str | Path,
    min_confidence: float,
    window_s: float,
    place_sigma_m: float,
) -> ImportedTrial:
    check_input_file(domain, "domain file")
    trial = read_trial(trial_dir)
    quality = participant_quality(setup).get(trial.participant)
    if quality == "impossible":
        raise InputFileError(
            f"participant {trial.participant} is marked 'impossible' (no usable calibration)",
            trial_dir,
        )
    steps = read_instructions(setup, trial.figure)
    blocks = read_blocks(setup)
    xy = trial.table_xy_m.copy()
    valid = np.isfinite(xy).all(axis=1) & np.isfinite(trial.t_s)
    valid &= np.nan_to_num(trial.confidence, nan=0.0) >= min_confidence
    if not valid.any():
        raise InputFileError(f"no gaze sample with confidence >= {min_confidence:g}", trial_dir)
    xy[~valid] = np.nan
    order = np.argsort(trial.t_s, kind="stable")
    keep = np.concatenate([[True], np.diff(trial.t_s[order]) > 0])
    order = order[keep]
    name = f"{trial.figure}-{trial.participant}".replace("_", "-")
    if not PDDL_NAME.fullmatch(name):
        raise InputFileError(
            f"figure and participant folder names make the PDDL name '{name[:60]}', which "
            "is not a PDDL name (letters, digits, '-' and '_', starting with a letter)",
            trial_dir,
        )
    problem_text, instructed = problem_pddl(name, steps)
    # The executed order: the participant's last grasp of each block (instructed order
    # where a block was never grasped).
    moved = [s for s in steps if s.index > 0]
    last_grasp = {
        s.block: max(
            (t for t, e, b in trial.events if e == "grasp" and b == s.block), default=float("inf")
        )
        for s in moved
    }
    done = sorted(moved, key=lambda s: (last_grasp[s.block], s.index))
    by_step = {s.index: (instructed[2 * i], instructed[2 * i + 1]) for i, s in enumerate(moved)}
    plan = [a for s in done for a in by_step[s.index]]
    executed_steps = [steps[0], *done]
    labels, segments, notes = _labels(trial, executed_steps, valid, window_s)
    out = Path(out_dir)
    moved = done
    positions = {f"b{s.block}": s.origin.centre_m for s in moved}
    positions.update({f"d{s.index}": s.destination.centre_m for s in steps})
    targets = []
    for s in moved:
        targets += [s.origin.centre_m, s.destination.centre_m]
    items = [f"b{s.block}" if i % 2 == 0 else f"d{s.index}" for s in moved for i in range(2)]
    truth = DemoTruth(
        domain=relative_to(domain, out),
        problem="problem.pddl",
        table=PLATE,
        plan=plan,
        steps=[
            (p.strip("()").split()[0], p.strip("()").split()[1], p.strip("()").split()[2])
            for p in plan
        ],
        items=items,
        positions_m=positions,
        targets_m=targets,
        segments=sorted(segments, key=lambda s: s.step),
        source=f"GAIPAT {trial.participant}/{trial.figure} ({quality or 'unknown'} calibration)"
        + ("; " + "; ".join(notes) if notes else ""),
        instructed_plan=instructed,
    )
    scene = Scene(
        table=PLATE,
        objects={
            f"b{s.block}": SceneObject(
                xy_m=s.origin.centre_m, size_m=0.032, colour=blocks.get(s.block, ("", None))[1]
            )
            for s in moved
        },
        locations={f"d{s.index}": s.destination.centre_m for s in steps},
    )
    with staged_folder(out, replaces=DEMO_FILES) as folder:  # replaced as a unit
        atomic_write_text(folder / "problem.pddl", problem_text)
        atomic_write_text(folder / PLACES_FILENAME, slot_places(steps, place_sigma_m).to_toml(name))
        write_fixations_csv(folder / "fixations.csv", trial.t_s[order], xy[order], labels[order])
        write_model(folder / "scene.json", scene)
        write_model(folder / "truth.json", truth)
    return ImportedTrial(
        out, trial.participant, trial.figure, len(moved), int(valid.sum()), len(valid)
    )


def trial_dirs(root: str | Path) -> list[Path]:
    """Trial folders under ``root``.

    That is ``root`` itself if it holds ``gazepoints.csv``, else every
    ``<participant>/<figure>/table`` below it.
    """
    root = Path(root)
    if (root / "gazepoints.csv").exists():
        return [root]
    return sorted(p.parent for p in root.rglob("gazepoints.csv") if p.parent.name == "table")


def import_many(
    root: str | Path,
    setup: str | Path,
    out_dir: str | Path,
    domain: str | Path,
    min_confidence: float = 0.6,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[list[ImportedTrial], list[tuple[Path, str]]]:
    """Import every trial under ``root``; trials that fail are skipped with the reason.

    Returns:
        The imported trials and the skipped ones as ``(folder, reason)``.
    """
    dirs = trial_dirs(root)
    if not dirs:
        raise InputFileError("no GAIPAT trial folders (<participant>/<figure>/table)", root)
    done, skipped = [], []
    for i, d in enumerate(dirs):
        target = (
            Path(out_dir)
            if len(dirs) == 1
            else Path(out_dir) / d.parent.parent.name / d.parent.name
        )
        try:
            done.append(import_trial(d, setup, target, domain, min_confidence))
        except GlideError as err:
            skipped.append((d, str(err)))
        if progress is not None:
            progress(i + 1, len(dirs))
    return done, skipped
