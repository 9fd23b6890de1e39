"""Instance-learning benchmark on rendered table tops (pybullet's camera, segmentation as truth).

Run: ``python benchmarks/bench_learning.py [--layouts 20] [--figure out/learning.png]``
(needs ``pip install -e '.[sim]'``).

Each seeded layout holds 5-8 cubes (4.5-7 cm) on a round table: the task's objects,
and distractors no step uses of a similar colour (the same class in another shade,
or the neighbouring hue class), some placed 8-10 cm from a task object so that they
show inside its crops. Every layout is rendered under two lighting settings
(bright and even; low, oblique and with shadows) by a static camera at a random
bearing, 50-75 degrees above the table. Grounded fixations are simulated per task
object as ``glide simulate`` does (dwells with an offset of 1.5 cm s.d. and 0.5 cm
jitter per sample), plus a grounding error of the instance (1 cm s.d.) and 10% of
fixations on a neighbour (glances); one empty place (a bin) is grounded too.

Scores:

* learnt correctly: colour class right (the class the cube's colour was drawn
  from) and the learnt mask's IoU with the segmentation mask >= 0.5 (the paper:
  71%, by eye);
* the empty place learnt as ``no-object``;
* re-detection: every cube moved 2-5 cm in a random direction (and turned; no two
  cubes intersecting), a new
  image rendered; the learnt instance is searched within 10 cm of where it was
  learnt; correct when found within 1 cm of its true new centre.

Scene frames: the same layouts are also rendered from a head-worn camera (the
person at a random side of the table, the head turning after the gaze, 5 Hz), and
learnt from those frames, each fixation cropped from the frame nearest its time
(``--no-frames`` skips it); learnt correctly as above, the IoU the median over the
frames the instance was found in.

Baseline, measured in the same run: the re-detection of the backend's existing
appearance model (``perception.appearance.crops.learn_appearance`` + ``detect``).
"""

from __future__ import annotations

import argparse
import colorsys
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from common import table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))  # the tests' scene renderer (support.scene_render)

from support.scene_render import (  # noqa: E402
    Box,
    Lighting,
    oblique_camera,
    render_boxes,
)

from perception.appearance.crops import AppearanceError, detect, learn_appearance  # noqa: E402
from perception.appearance.instance_learning import InstanceLearner, View  # noqa: E402
from perception.geometry.camera import PinholeCamera  # noqa: E402

#: Hue (degrees) of each colour class drawn, and the classes next to it.
HUES = {
    "red": 0.0,
    "orange": 27.0,
    "yellow": 55.0,
    "green": 120.0,
    "cyan": 180.0,
    "blue": 225.0,
    "purple": 272.0,
    "magenta": 315.0,
}
NEIGHBOURS = {
    "red": ["orange", "magenta"],
    "orange": ["red", "yellow"],
    "yellow": ["orange", "green"],
    "green": ["yellow", "cyan"],
    "cyan": ["green", "blue"],
    "blue": ["cyan", "purple"],
    "purple": ["blue", "magenta"],
    "magenta": ["purple", "red"],
}
LIGHTS = {
    "even": Lighting((0.3, 0.2, 1.0), ambient=0.6, diffuse=0.4, specular=0.05, shadow=False),
    "low+shadows": Lighting(
        (1.0, -0.6, 0.7), ambient=0.35, diffuse=0.75, specular=0.1, shadow=True
    ),
}


def shade(colour: str, rng: np.random.Generator) -> tuple[float, float, float]:
    """An RGB colour of a class: its hue +- 6 degrees, saturation and value varied."""
    h = (HUES[colour] + rng.uniform(-6, 6)) % 360 / 360
    s = rng.uniform(0.65, 0.95)
    v = rng.uniform(0.7, 0.95)
    return colorsys.hsv_to_rgb(h, s, v)


def layout(rng: np.random.Generator) -> tuple[list[Box], list[str], list[str], tuple[float, float]]:
    """Boxes, their colour classes, which are task objects, and an empty place."""
    n = int(rng.integers(5, 9))
    n_distract = int(rng.integers(2, 4))
    n_task = n - n_distract
    classes = list(rng.choice(list(HUES), n_task, replace=False))
    boxes: list[Box] = []
    cls: list[str] = []
    roles: list[str] = []

    def free(xy: np.ndarray, size: float, min_gap: float) -> bool:
        if np.hypot(*xy) > 0.42:
            return False
        # circumscribed circles apart: turned cubes never intersect
        return all(
            np.hypot(*(xy - b.xy_m)) >= min_gap + (size + b.size_m) / np.sqrt(2) for b in boxes
        )

    for c in classes:
        for _ in range(1000):
            xy = rng.uniform(-0.42, 0.42, 2)
            size = float(rng.uniform(0.045, 0.07))
            if free(xy, size, 0.07):
                boxes.append(
                    Box(
                        f"{c}-{len(boxes)}",
                        (float(xy[0]), float(xy[1])),
                        size,
                        shade(c, rng),
                        float(rng.uniform(0, np.pi / 2)),
                    )
                )
                cls.append(c)
                roles.append("task")
                break
    for i in range(n_distract):
        target = boxes[i % n_task]
        c = cls[i % n_task] if rng.random() < 0.5 else str(rng.choice(NEIGHBOURS[cls[i % n_task]]))
        for _ in range(1000):
            ang = rng.uniform(0, 2 * np.pi)
            d = rng.uniform(0.08, 0.10)
            xy = np.asarray(target.xy_m) + d * np.array([np.cos(ang), np.sin(ang)])
            size = float(rng.uniform(0.045, 0.07))
            if free(xy, size, 0.005):
                boxes.append(
                    Box(
                        f"distractor-{i}",
                        (float(xy[0]), float(xy[1])),
                        size,
                        shade(c, rng),
                        float(rng.uniform(0, np.pi / 2)),
                    )
                )
                cls.append(c)
                roles.append("distractor")
                break
    for _ in range(1000):
        xy = rng.uniform(-0.4, 0.4, 2)
        if free(xy, 0.1, 0.05):
            return boxes, cls, roles, (float(xy[0]), float(xy[1]))
    raise RuntimeError("no empty place")


def fixations(
    centre: tuple[float, float], others: list[tuple[float, float]], rng: np.random.Generator
) -> np.ndarray:
    """Grounded fixations of one instance (metres), as described in the module docstring."""
    error = rng.normal(0, 0.01, 2)
    pts = []
    for _ in range(int(rng.integers(1, 3))):  # dwells
        offset = rng.normal(0, 0.015, 2)
        for _ in range(int(rng.integers(20, 50))):
            pts.append(np.asarray(centre) + error + offset + rng.normal(0, 0.005, 2))
    n_glance = int(0.1 * len(pts))
    if others and n_glance:
        near = min(others, key=lambda o: np.hypot(o[0] - centre[0], o[1] - centre[1]))
        for k in rng.choice(len(pts), n_glance, replace=False):
            pts[k] = np.asarray(near) + rng.normal(0, 0.005, 2)
    return np.array(pts)


def head_camera(eye: np.ndarray, target: np.ndarray) -> PinholeCamera:
    """A 480 x 360 camera at ``eye`` looking at ``target`` (OpenCV axes), 60 deg vertical."""
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    pose[:3, 3] = eye
    f = 180.0 / np.tan(np.radians(30.0))
    return PinholeCamera(480, 360, f, f, 239.5, 179.5, pose)


def head_frames(
    boxes: list[Box],
    fx: dict[str, np.ndarray],
    light: Lighting,
    rng: np.random.Generator,
) -> tuple[list[View], dict[str, np.ndarray], list[np.ndarray]]:
    """Scene frames of a head-worn camera while the person looks at each instance in turn.

    The fixations are given times (60 Hz, one instance after another, 0.5 s apart);
    the person stands 0.9 m from the table's centre at a random bearing, eyes 0.8 m
    above the table, and the head turns after the gaze (150 ms lag, smoothed, 5 cm
    off the gaze point, 2 cm of sway); frames at 5 Hz.

    Returns:
        The frames (views with times), the fixation times per instance, and each
        frame's segmentation (box index per pixel, -1 elsewhere).
    """
    times: dict[str, np.ndarray] = {}
    t0 = 0.0
    for name, pts in fx.items():
        times[name] = t0 + np.arange(len(pts)) / 60.0
        t0 = float(times[name][-1]) + 0.5
    all_t = np.concatenate(list(times.values()))
    all_xy = np.concatenate(list(fx.values()))
    order = np.argsort(all_t)
    all_t, all_xy = all_t[order], all_xy[order]
    bearing = rng.uniform(0, 2 * np.pi)
    person = 0.9 * np.array([np.cos(bearing), np.sin(bearing)])
    look = all_xy[0].copy()
    views, segs = [], []
    for t_s in np.arange(0.0, all_t[-1] + 0.2, 0.2):
        i = min(int(np.searchsorted(all_t, t_s - 0.15)), len(all_t) - 1)
        look = 0.5 * look + 0.5 * all_xy[i]
        eye = np.array([*person, 0.8]) + rng.normal(0.0, 0.02, 3)
        cam = head_camera(eye, np.array([*(look + rng.normal(0.0, 0.05, 2)), 0.0]))
        shot = render_boxes(boxes, cam, light)
        views.append(View(shot.image_bgr, cam, f"frame {t_s:.1f} s", float(t_s)))
        segs.append(shot.body_of_px)
    return views, times, segs


def move_all(boxes: list[Box], rng: np.random.Generator) -> list[Box]:
    """Every box moved 2-5 cm in a random direction and turned, none intersecting another."""
    moved: list[Box] = []
    for b in boxes:
        for _ in range(200):
            ang = rng.uniform(0, 2 * np.pi)
            d = rng.uniform(0.02, 0.05)
            xy = (b.xy_m[0] + d * np.cos(ang), b.xy_m[1] + d * np.sin(ang))
            clear = all(
                np.hypot(xy[0] - o.xy_m[0], xy[1] - o.xy_m[1]) >= (b.size_m + o.size_m) / np.sqrt(2)
                for o in moved + boxes[len(moved) + 1 :]
            )
            if clear:
                break
        else:
            xy = b.xy_m  # boxed in: stays
        moved.append(Box(b.name, xy, b.size_m, b.rgb, b.yaw_rad + rng.uniform(-0.3, 0.3)))
    return moved


def iou(a: np.ndarray, b: np.ndarray) -> float:
    union = float((a | b).sum())
    return float((a & b).sum()) / union if union else 0.0


def goal_figure(out: Path) -> Path:
    """Run the learning job on the bundled sort-6 (grounded, a rendered image): its Fig. 8."""
    import tempfile

    import cv2

    import glide_plan as glide
    from glide_plan.execution.backends.pybullet_world import COLOURS
    from glide_plan.learning.appearance_job import learn_appearances, write_learnt
    from grounding.demos.demo_folder import read_scene
    from perception.appearance.static_camera import camera_file_text

    example = ROOT / "examples" / "sort-6"
    task = glide.load_task(
        ROOT / "domains" / "sort" / "domain.pddl",
        ROOT / "domains" / "sort" / "problems" / "sort-6.pddl",
    )
    with tempfile.TemporaryDirectory() as tmp:
        grounded = Path(tmp) / "grounded.json"
        glide.write_grounded(
            grounded, glide.ground(task, example / "fixations.csv", glide.CircleTable(0.6))
        )
        scene = read_scene(example / "scene.json")
        cam = oblique_camera(1.6, 65, -90)
        boxes = [
            Box(n, o.xy_m, o.size_m, COLOURS[o.colour or "blue"][:3])
            for n, o in scene.objects.items()
        ]
        cv2.imwrite(str(Path(tmp) / "scene.png"), render_boxes(boxes, cam).image_bgr)
        (Path(tmp) / "camera.toml").write_text(camera_file_text(cam))
        job = learn_appearances(
            grounded,
            [(Path(tmp) / "scene.png", Path(tmp) / "camera.toml")],
            example / "fixations.csv",
        )
        write_learnt(out, job)
    return out / job.model.figure


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--layouts", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--verbose", action="store_true")
    parser.add_argument(
        "--no-frames", action="store_true", help="skip the head-worn scene-frames line"
    )
    parser.add_argument(
        "--figure-dir",
        type=Path,
        default=ROOT / "out" / "bench_learning",
        help="where glide learn's folder for the bundled sort-6 (with its Fig. 8) is written",
    )
    args = parser.parse_args()
    print(f"goal appearance: {goal_figure(args.figure_dir)}")

    rows = []
    learnt_ok = learnt_n = empty_ok = empty_n = 0
    redet_ok = redet_n = base_ok = base_n = 0
    errors_cm: list[float] = []
    ious: list[float] = []
    fails: list[str] = []
    fit_s: list[float] = []
    frames_ok = frames_n = 0
    frames_s: list[float] = []
    frames_n_views: list[int] = []
    for li, light_name in enumerate(LIGHTS):
        light = LIGHTS[light_name]
        l_ok = l_n = r_ok = r_n = 0
        for k in range(args.layouts):
            rng = np.random.default_rng(args.seed * 1000 + k)
            boxes, cls, roles, empty_xy = layout(rng)
            cam_rng = np.random.default_rng(args.seed * 1000 + k + 500_000)
            cam = oblique_camera(
                float(cam_rng.uniform(1.2, 1.5)),
                float(cam_rng.uniform(50, 75)),
                float(cam_rng.uniform(0, 360)),
            )
            shot = render_boxes(boxes, cam, light)
            fix_rng = np.random.default_rng(args.seed * 1000 + k + 900_000 + li)
            task = [i for i, r in enumerate(roles) if r == "task"]
            fx = {}
            for i in task:
                others = [b.xy_m for j, b in enumerate(boxes) if j != i]
                fx[boxes[i].name] = fixations(boxes[i].xy_m, others, fix_rng)
            fx["bin"] = fixations(empty_xy, [], fix_rng)
            sigma = {
                n: float(np.sqrt(np.linalg.eigvalsh(np.cov(p.T)).max())) for n, p in fx.items()
            }
            view = View(shot.image_bgr, cam, f"layout {k} {light_name}")
            t0 = time.perf_counter()
            learner = InstanceLearner().fit(fx, [view], sigma)
            fit_s.append(time.perf_counter() - t0)
            empty_n += 1
            empty_ok += learner.appearances_["bin"].status == "no-object"
            if not args.no_frames:
                head_rng = np.random.default_rng(args.seed * 1000 + k + 300_000 + li)
                frames, times, segs = head_frames(boxes, fx, light, head_rng)
                t0 = time.process_time()
                from_frames = InstanceLearner().fit(fx, frames, sigma, fixation_times_s=times)
                frames_s.append(time.process_time() - t0)
                frames_n_views.append(len(frames))
                for i in task:
                    app = from_frames.appearances_[boxes[i].name]
                    scores = [iou(m, segs[v] == i) for v, m in app.masks.items()]
                    good = (
                        app.status == "learnt"
                        and app.colour == cls[i]
                        and statistics.median(scores) >= 0.5
                    )
                    frames_ok += good
                    frames_n += 1
                    if not good:
                        fails.append(
                            f"layout {k} {light_name} {boxes[i].name} from frames: learnt "
                            f"{app.colour} (true {cls[i]}), median IoU "
                            f"{statistics.median(scores) if scores else 0.0:.2f}"
                        )
            # moved scene
            move_rng = np.random.default_rng(args.seed * 1000 + k + 700_000)
            moved = move_all(boxes, move_rng)
            shot2 = render_boxes(moved, cam, light)
            view2 = View(shot2.image_bgr, cam, "moved")
            for i in task:
                name = boxes[i].name
                app = learner.appearances_[name]
                truth = shot.body_of_px == i
                score = (
                    iou(app.masks.get(0, np.zeros_like(truth)), truth)
                    if app.status == "learnt"
                    else 0.0
                )
                ok = app.status == "learnt" and app.colour == cls[i] and score >= 0.5
                ious.append(score)
                learnt_n += 1
                l_n += 1
                learnt_ok += ok
                l_ok += ok
                if not ok:
                    fails.append(
                        f"layout {k} {light_name} {name}: learnt {app.colour} (true {cls[i]}), IoU {score:.2f}"
                    )
                # re-detection, near where it was learnt (the grounded place)
                redet_n += 1
                r_n += 1
                if app.status == "learnt":
                    found = learner.detect(name, view2, np.median(fx[name], axis=0), radius_m=0.10)
                    if found.status == "found":
                        err = float(np.hypot(*(found.table_xy_m - np.asarray(moved[i].xy_m))))
                        errors_cm.append(err * 100)
                        hit = err <= 0.01
                        redet_ok += hit
                        r_ok += hit
                        if not hit:
                            fails.append(
                                f"layout {k} {light_name} {name}: re-detected {err * 100:.1f} cm off"
                            )
                    else:
                        fails.append(f"layout {k} {light_name} {name}: not re-detected")
                # baseline: the backend's appearance model on the same crops
                base_n += 1
                try:
                    uv = cam.project(np.column_stack([fx[name], np.zeros(len(fx[name]))]))
                    half = int(0.07 * cam.fx_px / np.linalg.norm(cam.world_from_camera[:3, 3]))
                    old = learn_appearance(shot.image_bgr, [tuple(x) for x in uv[:40]], half)
                    guess = cam.project(
                        np.array([[*np.median(fx[name], axis=0), boxes[i].size_m / 2]])
                    )[0]
                    hit_uv = detect(
                        shot2.image_bgr, old, (float(guess[0]), float(guess[1])), 2 * half
                    )
                    if hit_uv is not None:
                        xy = cam.ray_to_plane(np.array([hit_uv]), boxes[i].size_m / 2)[0, :2]
                        base_ok += float(np.hypot(*(xy - np.asarray(moved[i].xy_m)))) <= 0.01
                except AppearanceError:
                    pass
        rows.append([light_name, str(l_n), f"{l_ok / l_n:.1%}", f"{r_ok / r_n:.1%}"])
    print(table(rows, ["lighting", "instances", "learnt correctly", "re-detected <= 1 cm"]))
    print()
    print(f"layouts: {args.layouts} x {len(LIGHTS)} lightings; task instances: {learnt_n}")
    print(
        f"learnt correctly (colour class right, mask IoU >= 0.5): {learnt_ok}/{learnt_n} = {learnt_ok / learnt_n:.1%}   (target >= 95%; paper 71%)"
    )
    print(f"median mask IoU: {statistics.median(ious):.3f}")
    print(f"empty place learnt as no-object: {empty_ok}/{empty_n}")
    print(
        f"re-detected within 1 cm after a 2-5 cm move: {redet_ok}/{redet_n} = {redet_ok / redet_n:.1%}   (target >= 95%)"
    )
    if errors_cm:
        print(
            f"re-detection error: median {statistics.median(errors_cm):.2f} cm, max {max(errors_cm):.2f} cm"
        )
    print(
        f"baseline (perception.appearance.crops learn_appearance + detect) re-detected within 1 cm: {base_ok}/{base_n} = {base_ok / base_n:.1%}"
    )
    print(f"fit time per scene: median {statistics.median(fit_s) * 1000:.0f} ms")
    if frames_n:
        print(
            f"from head-worn scene frames (5 Hz, each fixation cropped from the frame nearest "
            f"its time; median {statistics.median(frames_n_views):.0f} frames per scene): "
            f"learnt correctly {frames_ok}/{frames_n} = {frames_ok / frames_n:.1%}, "
            f"fit median {statistics.median(frames_s):.1f} s CPU"
        )
    if args.verbose or fails:
        print(f"\n{len(fails)} failures:")
        for f in fails[:40]:
            print("  " + f)


if __name__ == "__main__":
    main()
