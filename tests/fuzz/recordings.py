"""Fuzz cases for the readers added in the second wave: vendor exports, markers, SLAM
trajectories, ``glide learn`` inputs, known places, declared colours, fused grounding.

:func:`add_to_template` puts their valid inputs into the harness's work folder (the
vendor fixtures of ``tests/data/recordings``, a markers file, a TUM trajectory, a
rendered table image with its camera file, a ``places.toml``, an attributes file);
:func:`recording_case` makes one seeded mutation of one kind; :func:`seed_cases`
the fixed cases (special files in place of each new input).
"""

from __future__ import annotations

import functools
import gzip
import random
import shutil
from collections.abc import Callable
from pathlib import Path

from fuzz.harness import DEV_ZERO, DIR, FIFO, ROOT, Case

REC = "rec"
#: ``glide import`` command -> (fixture folder, options, mutable files by format).
IMPORTS: dict[str, tuple[str, tuple[str, ...], dict[str, tuple[str, ...]]]] = {
    "pupil-surface": (
        "pupil-surface",
        ("--surface-size", "0.5,0.5"),
        {
            "csv": (
                "surfaces/gaze_positions_on_surface_Table.csv",
                "surfaces/fixations_on_surface_Table.csv",
            )
        },
    ),
    "neon-surface": (
        "neon-surface",
        ("--surface-size", "0.6,0.4", "--fixations", "vendor"),
        {"csv": ("gaze.csv", "fixations.csv", "surface_positions.csv", "sections.csv")},
    ),
    "neon": (
        "invisible-cloud",
        ("--fixations", "ivt"),
        {
            "csv": ("gaze.csv", "world_timestamps.csv", "events.csv", "fixations.csv"),
            "json": ("info.json", "scene_camera.json"),
        },
    ),
    "neon-native": (
        "neon-native",
        (),
        {
            "bin": (
                "gaze ps1.raw",
                "gaze ps1.time",
                "worn ps1.raw",
                "gaze.dtype",
                "calibration.bin",
            ),
            "json": ("info.json",),
        },
    ),
    "pupil-player": (
        "pupil-player",
        (),
        {"csv": ("gaze_positions.csv", "world_timestamps.csv"), "bin": ("world.intrinsics",)},
    ),
    "tobii": (
        "tobii-glasses2",
        ("--fixations", "none"),
        {"gz": ("segments/1/livedata.json.gz",)},  # recording.json is not read
    ),
    "tobii-g3": ("tobii-glasses3", ("--fixations", "none"), {"gz": ("gazedata.gz",)}),
    "tobii-pro-lab": (
        "tobii-pro-lab-glasses",
        ("--fixations", "ivt"),
        {"csv": ("Data Export.tsv",)},
    ),
}

MARKERS = 'family = "tag36h11"\nsize_m = 0.06\n[tags]\n0 = [0.0, 0.0, 0.0]\n1 = [0.4, 0.0, 90.0]\n'
POSES = "".join(f"{0.1 * k:.1f} {0.01 * k:.2f} 0 0.5 0 0 0 1\n" for k in range(20))
PLACES = "[building-area]\nxy_m = [0.1, -0.05]\nsigma_m = 0.03\n"
PLACES_ARGV = ("--places", "places.toml", "--out", "out/g.json")
ATTRIBUTES = '[colour]\nblue-1 = "blue"\nred-1 = "red"\n'
TOWER = (
    "--domain",
    "domains/tower/domain.pddl",
    "--problem",
    "domains/tower/problems/tower-5.pddl",
)


def add_to_template(folder: Path) -> None:
    """The valid inputs of the second-wave readers, under ``folder``."""
    import cv2
    import numpy as np

    shutil.copytree(ROOT / "tests" / "data" / "recordings", folder / REC)
    # a scene video (no tags in view) so that --markers reads its files before refusing
    writer = cv2.VideoWriter(
        str(folder / REC / "invisible-cloud" / "scene.mp4"),
        cv2.VideoWriter_fourcc(*"mp4v"),  # type: ignore[attr-defined]
        30,
        (64, 48),
    )
    for _ in range(5):
        writer.write(np.full((48, 64, 3), 128, np.uint8))
    writer.release()
    (folder / "markers.toml").write_text(MARKERS)
    (folder / "poses.txt").write_text(POSES)
    (folder / "places.toml").write_text(PLACES)
    (folder / "attributes.toml").write_text(ATTRIBUTES)
    shutil.copy(folder / "fix.csv", folder / "fix2.csv")
    from support.scene_render import Box, oblique_camera, render_boxes

    from grounding.demos.demo_folder import read_scene
    from perception.appearance.static_camera import camera_file_text

    scene = read_scene(ROOT / "examples" / "tower-5" / "scene.json")
    colours = {"blue": (200, 60, 30), "red": (40, 40, 210), "green": (40, 170, 40)}
    boxes = [
        Box(n, o.xy_m, o.size_m, colours.get(o.colour or "blue", (0, 200, 220)))
        for n, o in scene.objects.items()
    ]
    cam = oblique_camera(1.6, 65, -90, 240, 180, 50)
    (folder / "learn").mkdir()
    cv2.imwrite(str(folder / "learn" / "scene.png"), render_boxes(boxes, cam).image_bgr)
    (folder / "learn" / "camera.toml").write_text(camera_file_text(cam))


def import_argv(command: str, out: str = "out/demo", *extra: str) -> tuple[str, ...]:
    fixture, options, _ = IMPORTS[command]
    name = "tobii" if command == "tobii-g3" else command
    return ("import", name, f"{REC}/{fixture}", *options, *extra, "--out", out)


LEARN = (
    "learn",
    "g.json",
    "--image",
    "learn/scene.png",
    "--camera",
    "learn/camera.toml",
    "--out",
    "out/learnt",
)


# ------------------------------------------------------------------ mutators


def mutate_bytes(rng: random.Random, data: bytes) -> bytes:
    """A binary file cut, grown, flipped, emptied or replaced."""
    how = rng.choice(["cut", "flip", "empty", "junk", "repeat", "zeros", "one-byte"])
    if how == "cut":
        return data[: rng.randrange(max(len(data), 1))]
    if how == "flip":
        out = bytearray(data)
        for _ in range(rng.randint(1, 8)):
            if out:
                out[rng.randrange(len(out))] ^= 1 << rng.randrange(8)
        return bytes(out)
    if how == "empty":
        return b""
    if how == "junk":
        return data + bytes(rng.randrange(256) for _ in range(rng.randint(1, 64)))
    if how == "repeat":
        return data * rng.randint(2, 3)
    if how == "zeros":
        return bytes(len(data))
    return data[:1]


def mutate_gz(
    rng: random.Random, data: bytes, lines: Callable[[random.Random, bytes], bytes]
) -> bytes:
    """A gzip file: its compressed bytes broken, or its JSON lines mutated and recompressed."""
    if rng.random() < 0.3:
        return mutate_bytes(rng, data)
    return gzip.compress(lines(rng, gzip.decompress(data)))


def mutate_text_lines(rng: random.Random, data: bytes) -> bytes:
    """A text file (JSON lines, TUM rows): lines dropped, doubled, swapped or edited."""
    from fuzz.corpus import NUMBERS

    rows = data.decode("utf-8", "replace").splitlines()
    if not rows:
        return b"x\n"
    for _ in range(rng.randint(1, 4)):
        k = rng.randrange(len(rows))
        how = rng.choice(["drop", "double", "swap", "number", "cut", "garbage"])
        if how == "drop" and len(rows) > 1:
            del rows[k]
        elif how == "double":
            rows.insert(k, rows[k])
        elif how == "swap" and len(rows) > 1:
            j = rng.randrange(len(rows))
            rows[k], rows[j] = rows[j], rows[k]
        elif how == "number":
            tokens = rows[k].replace(",", " , ").split(" ")
            nums = [i for i, t in enumerate(tokens) if any(c.isdigit() for c in t)]
            if nums:
                tokens[rng.choice(nums)] = rng.choice(NUMBERS)
            rows[k] = " ".join(tokens).replace(" , ", ",")
        elif how == "cut":
            rows[k] = rows[k][: rng.randrange(len(rows[k]) + 1)]
        else:
            rows[k] = rng.choice(["{", "[]", "null", "\x00", "é" * 10, "1 2 3"])
    return ("\n".join(rows) + "\n").encode()


def recording_case(kind: str, rng: random.Random, tag: str) -> Case:
    """One seeded mutation of an input of ``kind`` (one of :data:`KINDS`)."""
    from fuzz.corpus import _mutate_csv, _mutate_json, _mutate_toml

    template = ROOT / "tests" / "data" / "recordings"
    if kind == "vendor":
        command = rng.choice(sorted(IMPORTS))
        fixture, _, formats = IMPORTS[command]
        fmt = rng.choice(sorted(formats))
        rel = rng.choice(formats[fmt])
        data = (template / fixture / rel).read_bytes()
        if fmt == "csv":
            new = _mutate_csv(rng, data)
        elif fmt == "json":
            new = _mutate_json(rng, data)
        elif fmt == "gz":
            new = mutate_gz(rng, data, mutate_text_lines)
        else:
            new = mutate_bytes(rng, data)
        return Case(
            "vendor",
            f"{tag} {command} {rel}",
            import_argv(command),
            files={f"{REC}/{fixture}/{rel}": new},
            outputs=("out/demo",),
        )
    if kind == "markers":
        command = rng.choice(["neon", "pupil-player", "neon-surface"])
        if command == "neon-surface":  # no --markers there: the markers reader via neon
            command = "neon"
        return Case(
            "markers",
            tag,
            import_argv(command, "out/demo", "--markers", "markers.toml"),
            files={"markers.toml": _mutate_toml(rng, MARKERS.encode())},
            outputs=("out/demo",),
        )
    if kind == "poses":
        return Case(
            "poses",
            tag,
            import_argv("neon", "out/demo", "--markers", "markers.toml", "--poses", "poses.txt"),
            files={"poses.txt": mutate_text_lines(rng, POSES.encode())},
            outputs=("out/demo",),
        )
    if kind == "learn":
        which = rng.choice(["camera", "image", "attributes"])
        if which == "camera":
            text = (ROOT / "tests" / "data" / "neon" / "scene_camera.json").read_bytes()
            if rng.random() < 0.5:  # a JSON camera file (Neon's scene_camera.json form)
                argv = tuple("learn/camera.json" if a == "learn/camera.toml" else a for a in LEARN)
                files: dict[str, bytes | str] = {"learn/camera.json": _mutate_json(rng, text)}
                return Case(
                    "learn", f"{tag} camera.json", argv, files=files, outputs=("out/learnt",)
                )
            return Case(
                "learn",
                f"{tag} camera.toml",
                LEARN,
                edits=(("learn/camera.toml", functools.partial(_mutate_toml, rng)),),
                outputs=("out/learnt",),
            )
        if which == "image":
            return Case(
                "learn",
                f"{tag} image",
                LEARN,
                edits=(("learn/scene.png", functools.partial(mutate_bytes, rng)),),
                outputs=("out/learnt",),
            )
        return Case(
            "learn",
            f"{tag} attributes",
            (*LEARN, "--attributes", "attributes.toml"),
            files={"attributes.toml": _mutate_toml(rng, ATTRIBUTES.encode())},
            outputs=("out/learnt",),
        )
    if kind == "places":
        return Case(
            "places",
            tag,
            ("ground", "fix.csv", *TOWER, "--table-radius", "0.6", *PLACES_ARGV),
            files={"places.toml": _mutate_toml(rng, PLACES.encode())},
            outputs=("out/g.json",),
        )
    if kind == "fused":
        fix = (ROOT / "examples" / "tower-5" / "fixations.csv").read_bytes()
        return Case(
            "fused",
            tag,
            ("ground", "fix.csv", "fix2.csv", *TOWER, "--table-radius", "0.6", "--out", "out/f/"),
            files={"fix2.csv": _mutate_csv(rng, fix)},
            outputs=("out/f",),
        )
    raise ValueError(kind)


KINDS = ("vendor", "vendor", "vendor", "markers", "poses", "learn", "places", "fused")


def seed_cases() -> list[Case]:
    """A folder, a FIFO and /dev/zero in place of each new input, and known bad values."""
    cases = []
    specials = (DIR, FIFO, DEV_ZERO)
    for special in specials:
        t = special.strip("<>")
        for command in ("neon", "pupil-player", "tobii", "tobii-g3", "neon-surface"):
            fixture, _, formats = IMPORTS[command]
            rel = next(iter(formats.values()))[0]
            cases.append(
                Case(
                    "vendor",
                    f"{command} {rel} {t}",
                    import_argv(command),
                    files={f"{REC}/{fixture}/{rel}": special},
                    invalid=True,
                    outputs=("out/demo",),
                )
            )
        for kind, rel, argv, outputs in [
            (
                "markers",
                "markers.toml",
                import_argv("neon", "out/demo", "--markers", "markers.toml"),
                "out/demo",
            ),
            (
                "poses",
                "poses.txt",
                import_argv(
                    "neon", "out/demo", "--markers", "markers.toml", "--poses", "poses.txt"
                ),
                "out/demo",
            ),
            ("learn", "learn/scene.png", LEARN, "out/learnt"),
            ("learn", "learn/camera.toml", LEARN, "out/learnt"),
            ("learn", "attributes.toml", (*LEARN, "--attributes", "attributes.toml"), "out/learnt"),
            (
                "places",
                "places.toml",
                (
                    "ground",
                    "fix.csv",
                    *TOWER,
                    "--table-radius",
                    "0.6",
                    "--places",
                    "places.toml",
                    "--out",
                    "out/g.json",
                ),
                "out/g.json",
            ),
            (
                "fused",
                "fix2.csv",
                (
                    "ground",
                    "fix.csv",
                    "fix2.csv",
                    *TOWER,
                    "--table-radius",
                    "0.6",
                    "--out",
                    "out/f/",
                ),
                "out/f",
            ),
        ]:
            cases.append(
                Case(
                    kind, f"{rel} {t}", argv, files={rel: special}, invalid=True, outputs=(outputs,)
                )
            )
    bad_places = {
        "nan": "[building-area]\nxy_m = [nan, 0.0]\nsigma_m = 0.03\n",
        "negative sigma": "[building-area]\nxy_m = [0.1, 0.0]\nsigma_m = -1\n",
        "unknown symbol": "[no-such]\nxy_m = [0.1, 0.0]\nsigma_m = 0.03\n",
        "both": "[building-area]\nxy_m = [0.1, 0.0]\nsigma_m = 0.03\ncov_m2 = [[1, 0], [0, 1]]\n",
        "singular cov": "[building-area]\nxy_m = [0.1, 0.0]\ncov_m2 = [[0, 0], [0, 0]]\n",
        "far away": "[building-area]\nxy_m = [1e300, 0.0]\nsigma_m = 0.03\n",
    }
    for name, text in bad_places.items():
        cases.append(
            Case(
                "places",
                name,
                ("ground", "fix.csv", *TOWER, "--table-radius", "0.6", *PLACES_ARGV),
                files={"places.toml": text.encode()},
                invalid=True,
                outputs=("out/g.json",),
            )
        )
    bad_markers = {
        "nan size": MARKERS.replace("0.06", "nan"),
        "zero size": MARKERS.replace("0.06", "0"),
        "no tags": MARKERS.split("[tags]")[0] + "[tags]\n",
        "tag id text": MARKERS.replace("1 = [", "one = ["),
        "two numbers": MARKERS.replace("[0.4, 0.0, 90.0]", "[0.4, 0.0]"),
        "inf yaw": MARKERS.replace("90.0", "inf"),
    }
    for name, text in bad_markers.items():
        cases.append(
            Case(
                "markers",
                name,
                import_argv("neon", "out/demo", "--markers", "markers.toml"),
                files={"markers.toml": text.encode()},
                invalid=True,
                outputs=("out/demo",),
            )
        )
    bad_poses = {
        "nan": POSES.replace("0.5 0 0 0 1", "nan 0 0 0 1", 1),
        "zero quaternion": POSES.replace("0 0 0 1", "0 0 0 0"),
        "time backwards": "1.0 0 0 0 0 0 0 1\n0.5 0 0 0 0 0 0 1\n",
        "seven columns": POSES.replace(" 1\n", "\n"),
        "empty": "",
    }
    for name, text in bad_poses.items():
        cases.append(
            Case(
                "poses",
                name,
                import_argv(
                    "neon", "out/demo", "--markers", "markers.toml", "--poses", "poses.txt"
                ),
                files={"poses.txt": text.encode()},
                invalid=True,
                outputs=("out/demo",),
            )
        )
    gz_bad = {"not gzip": b"plain text\n", "truncated": gzip.compress(b'{"a": 1}\n' * 50)[:30]}
    for name, data in gz_bad.items():
        cases.append(
            Case(
                "vendor",
                f"tobii-g3 {name}",
                import_argv("tobii-g3"),
                files={f"{REC}/tobii-glasses3/gazedata.gz": data},
                invalid=True,
                outputs=("out/demo",),
            )
        )
    return cases
