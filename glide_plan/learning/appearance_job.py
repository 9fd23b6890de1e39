"""The instance-learning job: a grounded plan and images of the scene -> appearances.

``glide learn`` (and :func:`learn_appearances`): each grounded instance's fixations
(those of its segments, from the fixation program the plan was grounded from) are
handed with the images and their static cameras to
:class:`perception.appearance.instance_learning.InstanceLearner`. The output folder holds:

* ``appearances.json``: :class:`LearntAppearances` (schema beside it in
  ``appearances.schema.json``): per instance its colour distribution, size in
  metres, mean colour, and the files below;
* ``instances/<instance>/mean.png`` (the mean appearance) and ``crop-NNN.png`` (the
  crops it was learnt from);
* ``learnt.png``: the paper's Fig. 8: crops per instance (left), mean appearances
  (middle), and the goal's appearance (right): the final arrangement, each object
  drawn with its learnt appearance at the place the plan puts it.

The folder is written to a temporary sibling and renamed into place: a failure
leaves nothing behind. Images are taken before the demonstration (the scene as it
was at the start): the instances learnt are the objects where they stood (version
0) and the places looked at.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from glide_plan.errors import LearnError
from glide_plan.execution.targets import make_targets, sizes_of
from glide_plan.learning.learnt_file import (
    APPEARANCES_FILENAME,
    GoalObject,
    ImageInfo,
    LearnJob,
    LearntAppearances,
    LearntInstance,
)
from grounding.report.grounded_plan import GroundedPlan, read_grounded
from perception.appearance.crops import AppearanceError
from perception.appearance.instance_learning import (
    COLOUR_CLASSES,
    InstanceAppearance,
    InstanceLearner,
    View,
)
from perception.appearance.static_camera import read_camera_file, read_image
from perception.errors import InputFileError
from perception.fixations.program import read_fixations
from perception.geometry.table import CircleTable, RectTable, TableOutline
from perception.io.files import staged_folder

logger = logging.getLogger(__name__)


def _table(grounded: GroundedPlan, path: Path) -> TableOutline:
    t = grounded.table
    if t.get("radius_m") is not None:
        return CircleTable(float(t["radius_m"]))
    if t.get("rect_m") is not None:
        xmin, ymin, xmax, ymax = (float(v) for v in t["rect_m"])
        return RectTable((xmin, ymin, xmax, ymax))
    raise InputFileError("grounded plan has no table outline", path)


def _instance_masks(grounded: GroundedPlan, t_s: np.ndarray) -> dict[str, np.ndarray]:
    out = {}
    for key, inst in grounded.instances.items():
        if inst.version != 0:
            continue
        keep = np.zeros(len(t_s), bool)
        for a, b in inst.segments_s:
            keep |= (t_s >= a) & (t_s <= b)
        out[key] = keep
    return out


def _frame_views(
    frames_dir: Path, times: dict[str, np.ndarray], learner: InstanceLearner
) -> tuple[list[View], list[ImageInfo]]:
    """The scene frames nearest the instances' (cropped) fixations, read as views."""
    from perception.appearance.scene_frames import CAMERA_FILE, read_frames_folder

    frames = read_frames_folder(frames_dir)
    frame_t = np.array([f.t_s for f in frames])
    wanted: set[int] = set()
    for t in times.values():
        if len(t) > learner.max_crops:  # the fixations the learner will crop
            t = t[np.linspace(0, len(t) - 1, learner.max_crops).round().astype(int)]
        gap = np.abs(t[:, None] - frame_t[None, :])
        near = gap.argmin(axis=1)
        wanted |= {
            int(k)
            for k, g in zip(near, gap.min(axis=1), strict=True)
            if g <= learner.max_frame_dt_s
        }
    views, infos = [], []
    for k in sorted(wanted):
        f = frames[k]
        views.append(View(read_image(f.image, f.camera), f.camera.camera, str(f.image), f.t_s))
        infos.append(ImageInfo(image=str(f.image), camera=str(frames_dir / CAMERA_FILE)))
    if not views:
        raise LearnError(
            f"{frames_dir}: no scene frame within {learner.max_frame_dt_s:g} s of the grounded "
            "fixations (are the frame times on the fixation program's clock?)"
        )
    logger.info("%d of %d scene frames are near grounded fixations", len(views), len(frames))
    return views, infos


def goal_arrangement(grounded: GroundedPlan) -> list[GoalObject]:
    """Where the plan leaves each object: its last place (and stack level), else its start."""
    targets = make_targets(grounded, sizes=sizes_of(grounded))
    final: dict[str, GoalObject] = {}
    for inst in grounded.instances.values():
        if inst.version == 0:
            final[inst.symbol] = GoalObject(symbol=inst.symbol, table_xy_m=inst.mean, level=0)
    moved = set()
    for t in targets.targets:
        if t.kind == "place":
            p = t.pose.pose.position
            final[t.object] = GoalObject(symbol=t.object, table_xy_m=(p.x, p.y), level=t.level)
            moved.add(t.object)
    picked = {t.object for t in targets.targets}
    # places (bins, areas) are not objects: keep what was picked, or never moved
    return [g for s, g in final.items() if s in picked or s in moved]


def _plan_fixations(grounded: GroundedPlan, gpath: Path) -> Path:
    """The fixation program a plan was grounded from: as recorded, or beside the plan."""
    recorded = Path(grounded.fixations.source)
    for candidate in (recorded, gpath.parent / recorded):
        if candidate.exists():
            return candidate
    raise InputFileError(
        f"the fixation program the plan was grounded from ({recorded}) is not found from "
        "here nor beside the plan: give {param}",
        gpath,
        parameter="fixations_path",
    )


def learn_appearances(
    grounded_path: str | Path,
    images: list[tuple[Path, Path]],
    fixations_path: str | Path | None = None,
    learner: InstanceLearner | None = None,
    frames: str | Path | None = None,
) -> LearnJob:
    """Learn the appearance of every instance of a grounded plan.

    Args:
        grounded_path: the grounded plan (``glide ground``).
        images: ``(image, camera file)`` pairs: a static camera's images of the table
            before the demonstration.
        fixations_path: the fixation program (default: the one the plan names).
        learner: hyper-parameters (default: :class:`InstanceLearner` defaults).
        frames: a scene-frames folder (:mod:`perception.appearance.scene_frames`): the eye
            tracker's frames with their head poses; each fixation is cropped from the
            frame nearest its time.

    Raises:
        GlideError: an unreadable file, a bad camera file, or an instance whose
            crops all fall outside the images.
    """
    gpath = Path(grounded_path)
    grounded = read_grounded(gpath)
    fpath = Path(fixations_path) if fixations_path is not None else _plan_fixations(grounded, gpath)
    if not images and frames is None:
        raise LearnError(
            "instance learning needs at least one image: give {param}", parameter="images"
        )
    program = read_fixations(fpath, _table(grounded, gpath))
    est = learner or InstanceLearner()
    masks = _instance_masks(grounded, program.t_s)
    times = {k: program.t_s[m] for k, m in masks.items()}
    views = []
    infos = []
    for image, camera_file in images:
        cam = read_camera_file(camera_file)
        views.append(View(read_image(image, cam), cam.camera, str(image)))
        infos.append(ImageInfo(image=str(image), camera=str(camera_file)))
    if frames is not None:
        more, more_infos = _frame_views(Path(frames), times, est)
        views += more
        infos += more_infos
    fixations = {k: program.table_xy_m[m] for k, m in masks.items()}
    empty = sorted(k for k, v in fixations.items() if len(v) == 0)
    if empty:
        raise InputFileError(
            f"instance '{empty[0]}': none of its grounded segments' fixations are in the "
            "fixation program (is it the one the plan was grounded from?)",
            fpath,
        )
    sigma = {
        k: float(np.sqrt(max(grounded.instances[k].cov[0][0], grounded.instances[k].cov[1][1])))
        for k in fixations
    }
    try:
        est.fit(fixations, views, sigma, fixation_times_s=times if frames is not None else None)
    except AppearanceError as err:
        raise LearnError(str(err)) from err
    apps: dict[str, InstanceAppearance] = est.appearances_
    model = LearntAppearances(
        grounded_plan=str(gpath),
        fixations=str(fpath),
        images=infos,
        background=[tuple(float(v) for v in row) for row in est.background_],
        instances={k: _instance_model(k, grounded, a) for k, a in apps.items()},
        goal=goal_arrangement(grounded),
        figure="learnt.png",
    )
    return LearnJob(model, apps, views, grounded)


def _instance_model(key: str, grounded: GroundedPlan, a: InstanceAppearance) -> LearntInstance:
    inst = grounded.instances[key]
    learnt = a.status == "learnt"
    used = [c for c in a.crops if c.used]
    b, g, r = (float(v) for v in a.mean_bgr)
    return LearntInstance(
        symbol=inst.symbol,
        version=inst.version,
        status=a.status,
        colour=a.colour,
        colour_probabilities={c: round(p, 4) for c, p in a.colour_probs.items() if p > 0},
        mean_bgr=(b, g, r),
        size_m=a.size_m if learnt and np.isfinite(a.size_m) else None,
        size_std_m=a.size_std_m if learnt and np.isfinite(a.size_std_m) else None,
        table_xy_m=inst.mean,
        n_fixations=a.n_fixations,
        n_crops=len(a.crops),
        n_crops_used=len(used),
        mean_crop=f"instances/{key}/mean.png" if learnt else None,
        crops=[f"instances/{key}/crop-{i:03d}.png" for i in range(len(used))],
    )


def check_declared_colours(job: LearnJob, declared: dict[str, str], source: str | Path) -> None:
    """Refuse declared colours that no learnt instance shows.

    Args:
        job: the learning job.
        declared: symbol -> colour class.
        source: where the declarations came from (for the message).

    Raises:
        LearnError: a declared colour is not a colour class, or no instance shows it.
    """
    from glide_plan.learning.names_from_appearance import check_declared_shown

    for symbol, colour in sorted(declared.items()):
        if colour not in COLOUR_CLASSES:
            raise LearnError(
                f"{source}: '{symbol}' is declared '{colour}', not a colour class "
                f"({', '.join(COLOUR_CLASSES)})"
            )
    check_declared_shown(declared, job.model, source)


def write_learnt(out: str | Path, job: LearnJob) -> None:
    """Write the learning job's folder atomically (temporary sibling, then rename).

    Args:
        out: the folder to write (replaced if it exists).
        job: the finished job.
    """
    import cv2

    from glide_plan.learning.learning_figure import plot_learnt

    target = Path(out)
    replaces = {"instances", job.model.figure, APPEARANCES_FILENAME, "appearances.schema.json"}
    # a locked temporary sibling swapped into place as a unit (perception.io.files): a kill
    # leaves the old folder or the new one, and its temporary is cleaned at the next run
    with staged_folder(target, replaces=replaces) as tmp:
        for key, app in job.appearances.items():
            folder = tmp / "instances" / key
            folder.mkdir(parents=True)
            if app.status == "learnt":
                cv2.imwrite(str(folder / "mean.png"), app.mean_crop_bgr)
            used = [c for c in app.crops if c.used]
            for i, c in enumerate(used):
                x0, y0, x1, y1 = c.box_xyxy
                cv2.imwrite(
                    str(folder / f"crop-{i:03d}.png"), job.views[c.view].image_bgr[y0:y1, x0:x1]
                )
        plot_learnt(job, tmp / job.model.figure)
        (tmp / APPEARANCES_FILENAME).write_text(job.model.model_dump_json(indent=2) + "\n")
        (tmp / "appearances.schema.json").write_text(
            json.dumps(LearntAppearances.model_json_schema(), indent=2) + "\n"
        )
