"""The fuzz cases: a seed corpus of known bad inputs, and seeded random mutations.

Paths are relative to the work folder :func:`harness.build_template` makes. The seed
corpus holds every bad input once found to end in more than one line (a traceback, a
half-written output); the mutations change one thing of a valid input at random (a cell, a JSON field, a TOML value, a PDDL token, an option value).
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import random
import re
from collections.abc import Callable
from pathlib import Path

from fuzz import recordings
from fuzz.harness import DEV_FULL, DEV_ZERO, DIR, FIFO, READ_ONLY_DIR, ROOT, Case

D = "domains/tower/domain.pddl"
P = "domains/tower/problems/tower-5.pddl"
#: Domain edits of the seed corpus that are valid PDDL GLIDE plans with.
VALID_PDDL = {"or in a precondition", "nested and", "undeclared parent type"}
P3 = "domains/tower/problems/tower-3.pddl"
G = ("--domain", D, "--problem", P, "--table-radius", "0.6")
GROUND = ("ground", "fix.csv", *G, "--out", "out/g.json")
GROUND_OUT = ("out/g.json",)
TRIAL = "gaipat/participants/245213/tb/table"
SETUP = "gaipat/setup"
IMPORT = ("import", "gaipat", TRIAL, "--setup", SETUP, "--out", "out/demo")
EXECUTE = ("execute", "g.json", "--backend", "dry-run", "--out", "out/t.json")

#: Values a fuzzed option, cell or field takes.
NUMBERS = ("nan", "inf", "-inf", "-1", "0", "1e308", "1e-320", "99999999999999999999999")
OPTION_VALUES = (*NUMBERS, "abc", "", "1e6", "-0", "0.5", "3")


def _text(rel: str) -> str:
    return (ROOT / rel).read_text(encoding="utf-8")


def _json_set(path: tuple[str | int, ...], raw: str) -> Callable[[bytes], bytes]:
    """An edit setting the JSON value at ``path`` to the JSON text ``raw``."""

    def edit(data: bytes) -> bytes:
        doc = json.loads(data)
        node = doc
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = "__FUZZ__"
        return json.dumps(doc, indent=1).replace('"__FUZZ__"', raw).encode()

    return edit


def _json_del(path: tuple[str | int, ...]) -> Callable[[bytes], bytes]:
    def edit(data: bytes) -> bytes:
        doc = json.loads(data)
        node = doc
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]
        return json.dumps(doc).encode()

    return edit


def _replace(old: str, new: str) -> Callable[[bytes], bytes]:
    def edit(data: bytes) -> bytes:
        text = data.decode()
        assert old in text, old
        return text.replace(old, new, 1).encode()

    return edit


def _problem(objects: str, init: str, goal: str, name: str = "t") -> bytes:
    return (
        f"(define (problem {name}) (:domain tower)\n (:objects {objects})\n"
        f" (:init {init})\n (:goal {goal}))\n"
    ).encode()


TOWER_DOMAIN = _text(D)
TOWER_5 = _text(P)


def _domain_with(old: str, new: str) -> bytes:
    assert old in TOWER_DOMAIN, old
    return TOWER_DOMAIN.replace(old, new, 1).encode()


def seed_cases() -> list[Case]:
    """Every known bad input, each a :class:`Case` that must end in one line."""
    cases: list[Case] = []

    def add(kind: str, name: str, argv: tuple[str, ...], **kw: object) -> None:
        kw.setdefault("invalid", True)
        cases.append(Case(kind, name, argv, **kw))  # type: ignore[arg-type]

    # --- inputs that are not regular files
    for special in (DIR, FIFO, DEV_ZERO):
        tag = special.strip("<>")
        add("files", f"fixations {tag}", GROUND, files={"fix.csv": special}, outputs=GROUND_OUT)
        add("files", f"domain {tag}", GROUND, files={D: special}, outputs=GROUND_OUT)
        add("files", f"problem {tag}", GROUND, files={P: special}, outputs=GROUND_OUT)
        add(
            "files",
            f"roles {tag}",
            ("plans", "--domain", D, "--problem", P, "--count"),
            files={"domains/tower/roles.toml": special},
        )
        add(
            "files",
            f"params {tag}",
            (*GROUND, "--params", "p.json"),
            files={"p.json": special},
            outputs=GROUND_OUT,
        )
        add("files", f"truth {tag}", ("evaluate", "demo"), files={"demo/truth.json": special})
        add(
            "files",
            f"fit truth {tag}",
            ("fit", "demo", "--out", "out/p.json"),
            files={"demo/truth.json": special},
            outputs=("out/p.json",),
        )
        add("files", f"grounded {tag}", EXECUTE, files={"g.json": special}, outputs=("out/t.json",))
        add(
            "files",
            f"scene {tag}",
            (*EXECUTE, "--scene", "s.json"),
            files={"s.json": special},
            outputs=("out/t.json",),
        )
        add(
            "files",
            f"geometry {tag}",
            GROUND,  # the task's geometry is read when it is loaded
            files={"domains/tower/geometry.toml": special},
            outputs=GROUND_OUT,
        )
        for name in ("gazepoints.csv", "events.csv", "pupil_info.csv"):
            add(
                "files",
                f"gaipat {name} {tag}",
                IMPORT,
                files={f"{TRIAL}/{name}": special},
                outputs=("out/demo",),
            )
        add(
            "files",
            f"gaipat instructions {tag}",
            IMPORT,
            files={f"{SETUP}/instructions_tb.csv": special},
            outputs=("out/demo",),
        )
    # --- output paths
    add("outputs", "ground --out existing folder", (*GROUND[:-1], "out"))
    add("outputs", "ground --out the input", (*GROUND[:-1], "fix.csv"))
    add("outputs", "ground --out below a file", (*GROUND[:-1], "fix.csv/g.json"))
    add("outputs", "ground --out ''", (*GROUND[:-1], ""))
    add("outputs", "ground --figure the domain", (*GROUND, "--figure", D), outputs=GROUND_OUT)
    add("outputs", "ground --figure = --out", (*GROUND, "--figure", "out/g.json"))
    add(
        "outputs",
        "ground --out read-only folder",
        (*GROUND[:-1], "ro/g.json"),
        files={"ro": READ_ONLY_DIR},
        invalid=os.geteuid() != 0,  # root writes into a read-only folder
    )
    # a link in the work folder, never the device itself: running as root, a rename onto
    # /dev/full would replace the system's device node
    add(
        "outputs",
        "ground --out a link to /dev/full",
        (*GROUND[:-1], "full"),
        files={"full": DEV_FULL},
    )
    add("outputs", "execute --out the input", (*EXECUTE[:-1], "g.json"))
    add("outputs", "fit --out the truth", ("fit", "demo", "--out", "demo/truth.json"))
    add("outputs", "schema --out the input", ("schema", "--out", "fix.csv"))
    add("outputs", "schema --out folder", ("schema", "--out", "out"))
    add("outputs", "import --out a file", (*IMPORT[:-1], "fix.csv"))
    add(
        "outputs",
        "simulate --out a file",
        ("simulate", "--domain", D, "--problem", P, "--out", "fix.csv"),
    )
    add(
        "outputs",
        "evaluate --figure the truth",
        ("evaluate", "demo", "--figure", "demo/truth.json"),
    )
    # --- nesting and size
    deep_json = ("[" * 1000 + "]" * 1000).encode()
    add(
        "nesting",
        "params JSON 1000 deep",
        (*GROUND, "--params", "p.json"),
        files={"p.json": deep_json},
        outputs=GROUND_OUT,
    )
    add(
        "nesting",
        "params JSON int of 5000 digits",
        (*GROUND, "--params", "p.json"),
        files={"p.json": b'{"lambda_m_m": ' + b"9" * 5000 + b"}"},
        outputs=GROUND_OUT,
    )
    add(
        "nesting",
        "roles TOML array 2000 deep",
        ("plans", "--domain", D, "--problem", P, "--count"),
        files={"domains/tower/roles.toml": b"x = " + b"[" * 2000 + b"]" * 2000 + b"\n"},
    )
    add(
        "nesting",
        "geometry TOML array 2000 deep",
        GROUND,  # the task's geometry is read when it is loaded
        files={"domains/tower/geometry.toml": b"x = " + b"[" * 2000 + b"]" * 2000 + b"\n"},
        outputs=GROUND_OUT,
    )
    goal = "(and " * 50 + "(on-area blue-1 building-area)" + ")" * 50
    add(
        "pddl",
        "goal of 50 nested and",
        ("plans", "--domain", D, "--problem", "p.pddl", "--count"),
        files={"p.pddl": _problem(PROBLEM_OBJECTS, PROBLEM_INIT, goal)},
    )
    add(
        "csv",
        "field over 131072 characters",
        GROUND,
        edits=(("fix.csv", lambda b: b + b"1.0," + b"9" * 140_000 + b",0.1,0\n"),),
        outputs=GROUND_OUT,
        # the reader takes a number too large for a float as non-finite: a missing sample
        invalid=False,
    )
    add(
        "csv",
        "label 1e300 (labels are ignored)",
        GROUND,
        edits=(
            ("fix.csv", _replace("0.0000,-0.44200,0.11454,0", "0.0000,-0.44200,0.11454,1e300")),
        ),
        outputs=GROUND_OUT,
        invalid=False,
    )
    # --- PDDL beyond what the fast reader takes: refused, or read by unified-planning
    pddl_domain = [
        (
            "or in a precondition",
            "(and (on-table ?c ?t) (hand-empty))",
            "(or (on-table ?c ?t) (hand-empty))",
        ),
        (
            "nested and",
            "(and (on-table ?c ?t) (hand-empty))",
            "(and (and (on-table ?c ?t)) (hand-empty))",
        ),
        (
            "() as an atom",
            "(and (on-table ?c ?t) (hand-empty))",
            "(and (on-table ?c ?t) () (hand-empty))",
        ),
        (
            "duplicate parameter",
            "(?c - cube ?t - surface)\n    :precondition (and (on-table",
            "(?t - cube ?t - surface)\n    :precondition (and (on-table",
        ),
        (
            "cyclic types",
            "(:types cube surface area)",
            "(:types cube - surface surface - cube area)",
        ),
        (
            "undeclared parent type",
            "(:types cube surface area)",
            "(:types cube - thing surface area)",
        ),
    ]
    for name, old, new in pddl_domain:
        add(
            "pddl",
            name,
            ("plans", "--domain", "d.pddl", "--problem", P, "--count"),
            files={"d.pddl": _domain_with(old, new)},
            # PDDL that GLIDE plans with (unified-planning reads it)
            invalid=name not in VALID_PDDL,
        )
        add(
            "pddl",
            f"{name} (ground)",
            ("ground", "fix.csv", "--domain", "d.pddl", "--problem", P, *G[-2:], *GROUND[-2:]),
            files={
                "d.pddl": _domain_with(old, new),
                "roles.toml": _text("domains/tower/roles.toml").encode(),
            },
            outputs=GROUND_OUT,
            invalid=name not in VALID_PDDL,
        )
    add(
        "pddl",
        "not in a goal",
        ("plans", "--domain", D, "--problem", "p.pddl", "--count"),
        files={"p.pddl": _problem(PROBLEM_OBJECTS, PROBLEM_INIT, "(and (not (hand-empty)))")},
        invalid=False,  # a negative goal: read by unified-planning
    )
    add(
        "pddl",
        "or in a goal",
        ("plans", "--domain", D, "--problem", "p.pddl", "--count"),
        files={
            "p.pddl": _problem(
                PROBLEM_OBJECTS,
                PROBLEM_INIT,
                "(or (on-area blue-1 building-area) (on-area red-1 building-area))",
            )
        },
        invalid=False,  # a disjunctive goal: read by unified-planning
    )
    add(
        "pddl",
        "goal true at the start (ground)",
        ("ground", "fix.csv", "--domain", D, "--problem", "p.pddl", *G[-2:], *GROUND[-2:]),
        files={"p.pddl": _problem(PROBLEM_OBJECTS, PROBLEM_INIT, "(and (hand-empty))")},
        outputs=GROUND_OUT,
    )
    add(
        "pddl",
        "goal true at the start (plans)",
        ("plans", "--domain", D, "--problem", "p.pddl", "--json"),
        files={"p.pddl": _problem(PROBLEM_OBJECTS, PROBLEM_INIT, "(and (hand-empty))")},
        invalid=False,
    )
    unused = " ".join(f"u{i}" for i in range(1000))
    add(
        "resources",
        "1000 unused objects",
        ("plans", "--domain", D, "--problem", "p.pddl", "--count"),
        files={
            "p.pddl": _problem(f"{PROBLEM_OBJECTS} {unused} - cube", PROBLEM_INIT, PROBLEM_GOAL)
        },
        invalid=False,
    )
    many = " ".join(f"u{i}" for i in range(100_000))
    add(
        "resources",
        "100,000 unused objects",
        ("plans", "--domain", D, "--problem", "p.pddl", "--count"),
        files={"p.pddl": _problem(f"{PROBLEM_OBJECTS} {many} - cube", PROBLEM_INIT, PROBLEM_GOAL)},
        invalid=False,
    )
    # 20,000 cubes on the table: hundreds of millions of stack actions, refused at the limit
    cubes = [f"c{i}" for i in range(20_000)]
    on_table = " ".join(f"(on-table {c} table)" for c in cubes)
    add(
        "resources",
        "20,000 init facts (reachable cubes)",
        ("--time-limit", "5", "plans", "--domain", D, "--problem", "p.pddl", "--count"),
        files={
            "p.pddl": _problem(
                f"{PROBLEM_OBJECTS} {' '.join(cubes)} - cube",
                f"{PROBLEM_INIT} {on_table}",
                PROBLEM_GOAL,
            )
        },
    )
    surfaces = " ".join(f"s{i}" for i in range(195))
    add(
        "resources",
        "tower-5 + 195 unused surfaces",
        ("plans", "--domain", D, "--problem", "p.pddl", "--count"),
        files={
            "p.pddl": _problem(
                f"{PROBLEM_OBJECTS} {surfaces} - surface", PROBLEM_INIT, PROBLEM_GOAL
            )
        },
        invalid=False,
    )
    # --- resource options
    for name, argv in (
        (
            "--slack 1000000",
            ("plans", "--domain", D, "--problem", P, "--count", "--slack", "1000000"),
        ),
        ("plans --sample 1000000", ("plans", "--domain", D, "--problem", P, "--sample", "1000000")),
        ("--samples 10000000", (*GROUND, "--method", "is", "--samples", "10000000")),
        ("--samples 1e23", (*GROUND, "--method", "is", "--samples", "99999999999999999999999")),
        (
            "simulate --rate 1e6",
            ("simulate", "--domain", D, "--problem", P, "--out", "out/s", "--rate", "1e6"),
        ),
        (
            "simulate --glances 1000000",
            ("simulate", "--domain", D, "--problem", P, "--out", "out/s", "--glances", "1000000"),
        ),
        (
            "simulate --distractors 1000000",
            (
                "simulate",
                "--domain",
                D,
                "--problem",
                P,
                "--out",
                "out/s",
                "--distractors",
                "1000000",
            ),
        ),
        (
            "simulate --count 1000000",
            ("simulate", "--domain", D, "--problem", P3, "--out", "out/s", "--count", "1000000"),
        ),
        (
            "plans tower-free-10 --max-states 1e9",
            (
                "plans",
                "--domain",
                D,
                "--problem",
                "domains/tower/problems/tower-free-10.pddl",
                "--count",
                "--slack",
                "1",
                "--max-states",
                "1000000000",
            ),
        ),
    ):
        add("resources", name, argv, outputs=("out/s", "out/g.json"))
    # --- option values
    for name, opt_argv in (
        ("--table-radius 1e308", (*GROUND[:6], "--table-radius", "1e308", *GROUND[-2:])),
        (
            "simulate --table-radius nan",
            ("simulate", "--domain", D, "--problem", P, "--out", "out/s", "--table-radius", "nan"),
        ),
        (
            "simulate --rate nan",
            ("simulate", "--domain", D, "--problem", P, "--out", "out/s", "--rate", "nan"),
        ),
        (
            "simulate --rate inf",
            ("simulate", "--domain", D, "--problem", P, "--out", "out/s", "--rate", "inf"),
        ),
        (
            "simulate --keep-out inf",
            ("simulate", "--domain", D, "--problem", P, "--out", "out/s", "--keep-out", "inf"),
        ),
        ("execute --table-pose nan,0,0,0", (*EXECUTE, "--table-pose", "nan,0,0,0")),
        ("execute --object-size inf", (*EXECUTE, "--object-size", "inf")),
        ("execute --max-sigma nan", (*EXECUTE, "--max-sigma", "nan")),
        ("import --min-confidence nan", (*IMPORT, "--min-confidence", "nan")),
        ("import --min-confidence 2", (*IMPORT, "--min-confidence", "2")),
        ("--slack -1 (click range)", ("plans", "--domain", D, "--problem", P, "--slack", "-1")),
        ("--samples 0 (click range)", (*GROUND, "--method", "is", "--samples", "0")),
        ("--seed abc (click type)", (*GROUND, "--seed", "abc")),
    ):
        add("options", name, opt_argv, outputs=("out/s", "out/g.json", "out/t.json", "out/demo"))
    # --- params
    for name, raw in (
        ("revisit_sigma_m Infinity", '{"revisit_sigma_m": Infinity}'),
        ("lambda_m_m NaN", '{"lambda_m_m": NaN}'),
        ("min_item_s 1e308", '{"min_item_s": 1e308}'),
        ("nested revisit_sigma_m 1e300", '{"instances": {"revisit_sigma_m": 1e300}}'),
        ("nested lambda_m_m 1e-320", '{"likelihood": {"lambda_m_m": 1e-320}}'),
        ("nested min_item_s 1e308", '{"segmentation": {"min_item_s": 1e308}}'),
        ("nested min_head_s -1", '{"segmentation": {"free_ends": {"min_head_s": -1}}}'),
    ):
        add(
            "params",
            name,
            (*GROUND, "--params", "p.json"),
            files={"p.json": raw.encode()},
            outputs=GROUND_OUT,
        )
    add(
        "params",
        "is with lambda_s_m Infinity",
        (*GROUND, "--method", "is", "--samples", "200", "--params", "p.json"),
        files={"p.json": b'{"lambda_s_m": Infinity}'},
        outputs=GROUND_OUT,
    )
    add(
        "params",
        "is with the largest lambdas allowed",
        (*GROUND, "--method", "is", "--samples", "200", "--params", "p.json"),
        files={"p.json": b'{"likelihood": {"lambda_m_m": 1.0, "lambda_s_m": 10.0}}'},
        outputs=GROUND_OUT,
        invalid=False,
    )
    # --- geometry
    for name, text in (
        ('default-size-m = "abc"', 'default-size-m = "abc"\n'),
        ('sizes = "big"', 'sizes = "big"\n'),
        ("default-size-m = nan", "default-size-m = nan\n"),
        ("default-size-m = inf", "default-size-m = inf\n"),
        ("default-size-m = 1e-320", "default-size-m = 1e-320\n"),
        ("sizes blue-1 = nan", "[sizes]\nblue-1 = nan\n"),
        ("misspelt key", "default-size = 0.05\n"),
    ):
        add(
            "geometry",
            name,
            GROUND,  # the task's geometry is read when it is loaded
            files={"domains/tower/geometry.toml": text.encode()},
            outputs=GROUND_OUT,
        )
    # --- grounded
    for name, path, raw in (
        ("negative covariance", ("instances", "blue-1", "cov"), "[[-1.0, 0.0], [0.0, 1e-4]]"),
        ("NaN mean", ("instances", "blue-1", "mean"), "[NaN, 0.1]"),
        ("inf cov", ("instances", "red-1", "cov"), "[[Infinity, 0.0], [0.0, 1e-4]]"),
        ("empty domain", ("domain",), '""'),
        ("no steps", ("plan", "steps"), "[]"),
    ):
        add(
            "grounded",
            name,
            EXECUTE,
            edits=(("g.json", _json_set(path, raw)),),
            outputs=("out/t.json",),
        )
    add(
        "grounded",
        "NaN mean --strict",
        (*EXECUTE, "--strict", "--max-sigma", "0.001"),
        edits=(("g.json", _json_set(("instances", "blue-1", "mean"), "[NaN, 0.1]")),),
        outputs=("out/t.json",),
    )
    add(
        "grounded",
        "double pick",
        EXECUTE,
        edits=(("g.json", _json_set(("plan", "steps", 2, "object"), '"blue-1"')),),
        outputs=("out/t.json",),
    )
    # --- truth
    for name, tpath, raw in (
        ("table {}", ("table",), "{}"),
        ("targets_m []", ("targets_m",), "[]"),
        ("NaN target", ("targets_m", 0), "[NaN, 0.0]"),
        ("NUL in problem path", ("problem",), '"pro\\u0000blem.pddl"'),
        ("5000-character path", ("problem",), '"' + "a" * 5000 + '.pddl"'),
        ("fewer steps than items", ("steps",), '[["pick", "blue-1", "table"]]'),
        ("negative radius", ("table", "radius_m"), "-0.6"),
    ):
        edits = (("demo/truth.json", _json_set(tpath, raw)),)
        add("truth", name, ("evaluate", "demo"), edits=edits)
        add(
            "truth",
            f"{name} (fit)",
            ("fit", "demo", "--out", "out/p.json"),
            edits=edits,
            outputs=("out/p.json",),
        )
    add(
        "truth",
        "evaluate --json with NaN boundary",
        ("evaluate", "demo", "--json"),
        edits=(("demo/truth.json", _json_set(("segments",), "[]")),),
        invalid=False,
    )
    # --- scene
    for name, path, raw in (
        ("NaN position", ("objects", "blue-1", "xy_m"), "[NaN, 0.1]"),
        ("inf size", ("objects", "blue-1", "size_m"), "Infinity"),
        ("negative radius", ("table", "radius_m"), "-1"),
        ("NaN radius", ("table", "radius_m"), "NaN"),
    ):
        add(
            "scene",
            name,
            (*EXECUTE, "--scene", "demo/scene.json"),
            edits=(("demo/scene.json", _json_set(path, raw)),),
            outputs=("out/t.json",),
        )
    # --- roles
    for name, old, new in (
        (
            "object = '??c'",
            'object = "c"\nlocation = "t"\nlooks-at = "object"',
            'object = "??c"\nlocation = "t"\nlooks-at = "object"',
        ),
        (
            "object equal to location",
            'object = "c"\nlocation = "t"\nlooks-at = "object"',
            'object = "t"\nlocation = "t"\nlooks-at = "object"',
        ),
        (
            "[pick] and [Pick]",
            "[place]",
            '[Pick]\nobject = "c"\nlocation = "t"\nlooks-at = "object"\n\n[place]',
        ),
        ("label = ''", '[stack]\nlabel = "place"', '[stack]\nlabel = ""'),
    ):
        add(
            "roles",
            name,
            ("plans", "--domain", D, "--problem", P, "--count"),
            edits=(("domains/tower/roles.toml", _replace(old, new)),),
        )
    # --- GAIPAT
    add(
        "gaipat",
        "participant folder name 'a b)'",
        ("import", "gaipat", "gp/a b)/tb/table", "--setup", SETUP, "--out", "out/demo"),
        files=_gaipat_copy("gp/a b)/tb/table"),
        outputs=("out/demo",),
    )
    add(
        "gaipat",
        "folder name 'a b)'",
        ("import", "gaipat", "gp/245213/a b)/table", "--setup", SETUP, "--out", "out/demo"),
        files=_gaipat_copy("gp/245213/a b)/table"),
        outputs=("out/demo",),
    )
    add(
        "gaipat",
        "block_id inf",
        IMPORT,
        edits=((f"{TRIAL}/events.csv", _replace(",grasp,7", ",grasp,inf")),),
        outputs=("out/demo",),
    )
    instr = f"{SETUP}/instructions_tb.csv"
    add(
        "gaipat",
        "instruction level inf",
        IMPORT,
        edits=((instr, _line_edit(2, lambda c: [*c[:-1], "inf"])),),
        outputs=("out/demo",),
    )
    add(
        "gaipat",
        "instructions with only step 0",
        IMPORT,
        edits=((instr, lambda b: b"\n".join(b.splitlines()[:2]) + b"\n"),),
        outputs=("out/demo",),
    )
    add(
        "gaipat",
        "duplicate instruction ids",
        IMPORT,
        edits=((instr, _line_edit(3, lambda c: ["1", *c[1:]])),),
        outputs=("out/demo",),
    )
    add(
        "gaipat",
        "missing --domain file",
        (*IMPORT, "--domain", "nowhere.pddl"),
        outputs=("out/demo",),
    )
    add(
        "gaipat",
        "confidence 2",
        IMPORT,
        edits=((f"{TRIAL}/pupil_info.csv", _column_edit(1, "2.0")),),
        outputs=("out/demo",),
    )
    add(
        "gaipat",
        "confidence inf",
        IMPORT,
        edits=((f"{TRIAL}/pupil_info.csv", _column_edit(1, "inf")),),
        outputs=("out/demo",),
    )
    add(
        "gaipat",
        "gaze in pixels",
        IMPORT,
        edits=((f"{TRIAL}/gazepoints.csv", _scale_columns((1, 2), 1000.0)),),
        outputs=("out/demo",),
    )
    add(
        "gaipat",
        "into a demo folder of another trial",
        IMPORT,
        files={"out/demo/truth.json": b"{}", "out/demo/problem.pddl": b"x"},
        outputs=("out/demo",),
        invalid=False,
    )
    add(
        "gaipat",
        "into a folder holding other files",
        IMPORT,
        files={"out/demo/truth.json": b"{}", "out/demo/other.txt": b"x"},
        outputs=("out/demo",),
        invalid=False,
    )
    cases += recordings.seed_cases()  # the readers added in the second wave
    return cases


PROBLEM_OBJECTS = "blue-1 red-1 - cube table - surface building-area - area"
PROBLEM_INIT = "(hand-empty) (empty building-area) (on-table blue-1 table) (on-table red-1 table)"
PROBLEM_GOAL = "(and (on-area blue-1 building-area) (on red-1 blue-1))"


def _gaipat_copy(rel: str) -> dict[str, bytes | str]:
    src = ROOT / "tests" / "data" / "gaipat" / "participants" / "245213" / "tb" / "table"
    return {f"{rel}/{p.name}": p.read_bytes() for p in sorted(src.iterdir())}


def _line_edit(index: int, change: Callable[[list[str]], list[str]]) -> Callable[[bytes], bytes]:
    def edit(data: bytes) -> bytes:
        lines = data.decode().splitlines()
        lines[index] = ",".join(change(lines[index].split(",")))
        return ("\n".join(lines) + "\n").encode()

    return edit


def _column_edit(column: int, value: str) -> Callable[[bytes], bytes]:
    def edit(data: bytes) -> bytes:
        lines = data.decode().splitlines()
        out = [lines[0]]
        for ln in lines[1:]:
            cells = ln.split(",")
            cells[column] = value
            out.append(",".join(cells))
        return ("\n".join(out) + "\n").encode()

    return edit


def _scale_columns(columns: tuple[int, ...], factor: float) -> Callable[[bytes], bytes]:
    def edit(data: bytes) -> bytes:
        lines = data.decode().splitlines()
        out = [lines[0]]
        for ln in lines[1:]:
            cells = ln.split(",")
            for c in columns:
                with contextlib.suppress(ValueError):
                    cells[c] = repr(float(cells[c]) * factor)
            out.append(",".join(cells))
        return ("\n".join(out) + "\n").encode()

    return edit


# ---------------------------------------------------------------- random mutations

_CELL_VALUES = (*NUMBERS, "", "abc", "1,2", '"', "\x00", "9" * 400, "0x10", "1_000", " 1 ")


def _mutate_csv(rng: random.Random, data: bytes) -> bytes:
    lines = data.decode().splitlines()
    op = rng.choice(
        ["cell", "cell", "cell", "drop-rows", "swap-rows", "truncate", "header", "scale", "bytes"]
    )
    if op == "cell":
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(lines))
            cells = lines[i].split(",")
            cells[rng.randrange(len(cells))] = rng.choice(_CELL_VALUES)
            lines[i] = ",".join(cells)
    elif op == "drop-rows":
        a = rng.randrange(1, len(lines))
        b = min(len(lines), a + rng.choice([1, 10, 100, 10_000]))
        del lines[a:b]
    elif op == "swap-rows":
        i, j = rng.randrange(1, len(lines)), rng.randrange(1, len(lines))
        lines[i], lines[j] = lines[j], lines[i]
    elif op == "truncate":
        text = "\n".join(lines)
        return text[: rng.randrange(len(text))].encode()
    elif op == "header":
        lines[0] = rng.choice(
            ["t,x", "x,y,t", "T,X,Y", "t,x,y,x", "", "t;x;y", "t,x,y,label,label"]
        )
    elif op == "scale":
        col = rng.randrange(3)
        factor = rng.choice([1000.0, 100.0, -1.0, 1e-3, 0.0])
        out = [lines[0]]
        for ln in lines[1:]:
            cells = ln.split(",")
            with contextlib.suppress(ValueError):
                cells[col] = repr(float(cells[col]) * factor)
            out.append(",".join(cells))
        lines = out
    else:
        raw = bytearray("\n".join(lines).encode())
        for _ in range(rng.randint(1, 20)):
            raw[rng.randrange(len(raw))] = rng.randrange(256)
        return bytes(raw)
    return ("\n".join(lines) + "\n").encode()


_JSON_VALUES = (
    "NaN",
    "Infinity",
    "-Infinity",
    "-1",
    "0",
    "1e308",
    "1e-320",
    "null",
    "true",
    '"abc"',
    '""',
    "[]",
    "{}",
    "[1, 2, 3]",
    "[[1, 2], [3, 4]]",
    "9" * 40,
    "[" * 300 + "]" * 300,
)


def _json_paths(node: object, prefix: tuple[str | int, ...] = ()) -> list[tuple[str | int, ...]]:
    out: list[tuple[str | int, ...]] = []
    if isinstance(node, dict):
        for k, v in node.items():
            out.append((*prefix, k))
            out += _json_paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node[:6]):
            out.append((*prefix, i))
            out += _json_paths(v, (*prefix, i))
    return out


def _mutate_json(rng: random.Random, data: bytes) -> bytes:
    doc = json.loads(data)
    op = rng.choice(["set", "set", "set", "set", "delete", "extra", "truncate"])
    if op == "truncate":
        return data[: rng.randrange(len(data))]
    paths = _json_paths(doc)
    if op == "extra" or not paths:
        doc["unknown_field"] = 1
        return json.dumps(doc).encode()
    path = rng.choice(paths)
    if op == "delete":
        return _json_del(path)(data)
    return _json_set(path, rng.choice(_JSON_VALUES))(data)


_TOML_VALUES = (
    '"abc"',
    '""',
    "nan",
    "inf",
    "-1",
    "0",
    "1e-320",
    "true",
    "[]",
    "{}",
    '"??c"',
    '"c"',
    '"t"',
    '"a"',
    '"object"',
    '"location"',
    "[[[[1]]]]",
)


def _mutate_toml(rng: random.Random, data: bytes) -> bytes:
    lines = data.decode().splitlines()
    op = rng.choice(["value", "value", "value", "key", "drop", "dup", "bytes"])
    assigns = [i for i, ln in enumerate(lines) if "=" in ln and not ln.lstrip().startswith("#")]
    if op == "value" and assigns:
        i = rng.choice(assigns)
        lines[i] = lines[i].split("=")[0] + "= " + rng.choice(_TOML_VALUES)
    elif op == "key" and assigns:
        i = rng.choice(assigns)
        _key, val = lines[i].split("=", 1)
        lines[i] = (
            rng.choice(["objekt", "Object", "looks_at", "default-size", "sizes", "moves"])
            + " ="
            + val
        )
    elif op == "drop" and len(lines) > 1:
        del lines[rng.randrange(len(lines))]
    elif op == "dup" and lines:
        i = rng.randrange(len(lines))
        lines.insert(i, lines[i])
    else:
        raw = bytearray("\n".join(lines).encode() or b"x")
        for _ in range(rng.randint(1, 5)):
            raw[rng.randrange(len(raw))] = rng.choice(b"[]=\"'#\n{},.x0")
        return bytes(raw)
    return ("\n".join(lines) + "\n").encode()


_PDDL_TOKENS = (
    "(",
    ")",
    "()",
    "(and",
    "(or",
    "(not",
    "(forall",
    "?c",
    "?t",
    "-",
    "cube",
    "object",
    "either",
    ":types",
    ":action",
    "(hand-empty)",
    "(= ?c ?t)",
    "blue-1",
    "table",
    ";",
)


def _mutate_pddl(rng: random.Random, data: bytes) -> bytes:
    text = re.sub(r";[^\n]*", "", data.decode())
    tokens = text.replace("(", " ( ").replace(")", " ) ").split()
    op = rng.choice(["delete", "insert", "swap", "duplicate", "truncate"])
    i = rng.randrange(len(tokens))
    if op == "delete":
        del tokens[i]
    elif op == "insert":
        tokens.insert(i, rng.choice(_PDDL_TOKENS))
    elif op == "swap":
        j = rng.randrange(len(tokens))
        tokens[i], tokens[j] = tokens[j], tokens[i]
    elif op == "duplicate":
        j = min(len(tokens), i + rng.randint(1, 12))
        tokens[i:i] = tokens[i:j]
    else:
        tokens = tokens[:i]
    return "\n".join(tokens).encode()  # one a line: an inserted ';' comments out one token


#: Options per command that take a value, with a valid base command.
_OPTION_TARGETS: tuple[tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]], ...] = (
    (
        ("plans", "--domain", D, "--problem", P),
        ("--slack", "--sample", "--limit", "--seed", "--max-states"),
        (),
    ),
    (GROUND, ("--samples", "--seed", "--beam", "--slack", "--estimate", "--method"), GROUND_OUT),
    (
        ("ground", "fix.csv", "--domain", D, "--problem", P, "--out", "out/g.json"),
        ("--table-radius", "--table-rect"),
        GROUND_OUT,
    ),
    (
        ("simulate", "--domain", D, "--problem", P3, "--out", "out/s"),
        (
            "--seed",
            "--count",
            "--plan-index",
            "--glances",
            "--distractors",
            "--table-radius",
            "--rate",
            "--keep-out",
        ),
        ("out/s",),
    ),
    (EXECUTE, ("--max-sigma", "--table-pose", "--object-size"), ("out/t.json",)),
    (IMPORT, ("--min-confidence",), ("out/demo",)),
    (("evaluate", "demo"), ("--samples", "--beam", "--method"), ()),
)


def _option_value(rng: random.Random, option: str) -> str:
    if option in ("--table-rect",):
        parts = [
            rng.choice(OPTION_VALUES) if rng.random() < 0.4 else f"{rng.uniform(-1, 1):.2f}"
            for _ in range(rng.choice([3, 4, 4, 5]))
        ]
        return ",".join(parts)
    if option == "--table-pose":
        return ",".join(rng.choice(OPTION_VALUES) if rng.random() < 0.4 else "0" for _ in range(4))
    return rng.choice(OPTION_VALUES)


def mutation_cases(n: int, seed: int = 0) -> list[Case]:
    """``n`` random cases, spread over the input kinds, from ``seed``."""
    rng = random.Random(seed)
    fix = (ROOT / "examples" / "tower-5" / "fixations.csv").read_bytes()
    roles = (ROOT / "domains" / "tower" / "roles.toml").read_bytes()
    geometry = (ROOT / "domains" / "tower" / "geometry.toml").read_bytes()
    instr = (ROOT / "tests" / "data" / "gaipat" / "setup" / "instructions_tb.csv").read_bytes()
    events = (
        ROOT
        / "tests"
        / "data"
        / "gaipat"
        / "participants"
        / "245213"
        / "tb"
        / "table"
        / "events.csv"
    ).read_bytes()
    kinds = [
        "csv",
        "params",
        "truth",
        "scene",
        "grounded",
        "roles",
        "geometry",
        "pddl",
        "options",
        "gaipat",
        *recordings.KINDS,
    ]
    cases = []
    for k in range(n):
        kind = kinds[k % len(kinds)]
        r = random.Random(rng.getrandbits(64))
        tag = f"m{k}"
        if kind in recordings.KINDS:
            cases.append(recordings.recording_case(kind, r, tag))
        elif kind == "csv":
            cases.append(
                Case("csv", tag, GROUND, files={"fix.csv": _mutate_csv(r, fix)}, outputs=GROUND_OUT)
            )
        elif kind == "params":
            cases.append(
                Case(
                    "params",
                    tag,
                    (*GROUND, "--params", "params.json"),
                    edits=(("params.json", functools.partial(_mutate_json, r)),),
                    outputs=GROUND_OUT,
                )
            )
        elif kind == "truth":
            argv = r.choice(
                [
                    ("evaluate", "demo"),
                    ("evaluate", "demo", "--json"),
                    ("fit", "demo", "--out", "out/p.json"),
                ]
            )
            cases.append(
                Case(
                    "truth",
                    tag,
                    argv,
                    edits=(("demo/truth.json", functools.partial(_mutate_json, r)),),
                    outputs=("out/p.json",),
                )
            )
        elif kind == "scene":
            cases.append(
                Case(
                    "scene",
                    tag,
                    (*EXECUTE, "--scene", "demo/scene.json"),
                    edits=(("demo/scene.json", functools.partial(_mutate_json, r)),),
                    outputs=("out/t.json",),
                )
            )
        elif kind == "grounded":
            argv = r.choice(
                [EXECUTE, (*EXECUTE, "--strict"), ("execute", "g.json", "--backend", "dry-run")]
            )
            cases.append(
                Case(
                    "grounded",
                    tag,
                    argv,
                    edits=(("g.json", functools.partial(_mutate_json, r)),),
                    outputs=("out/t.json",),
                )
            )
        elif kind == "roles":
            cases.append(
                Case(
                    "roles",
                    tag,
                    ("plans", "--domain", D, "--problem", P, "--count"),
                    files={"domains/tower/roles.toml": _mutate_toml(r, roles)},
                )
            )
        elif kind == "geometry":
            cases.append(
                Case(
                    "geometry",
                    tag,
                    GROUND,  # the task's geometry is read when it is loaded
                    files={"domains/tower/geometry.toml": _mutate_toml(r, geometry)},
                    outputs=GROUND_OUT,
                )
            )
        elif kind == "pddl":
            which = r.choice([D, P])
            data = (ROOT / which).read_bytes()
            argv = r.choice(
                [
                    ("plans", "--domain", D, "--problem", P, "--count"),
                    ("plans", "--domain", D, "--problem", P, "--json"),
                    GROUND,
                ]
            )
            cases.append(
                Case("pddl", tag, argv, files={which: _mutate_pddl(r, data)}, outputs=GROUND_OUT)
            )
        elif kind == "options":
            base, options, outputs = r.choice(_OPTION_TARGETS)
            option = r.choice(options)
            cases.append(
                Case(
                    "options",
                    f"{tag} {option}",
                    (*base, option, _option_value(r, option)),
                    outputs=outputs,
                )
            )
        else:
            target = r.choice(
                [(f"{SETUP}/instructions_tb.csv", instr), (f"{TRIAL}/events.csv", events)]
            )
            cases.append(
                Case(
                    "gaipat",
                    tag,
                    IMPORT,
                    files={target[0]: _mutate_csv(r, target[1])},
                    outputs=("out/demo",),
                )
            )
    return cases


def quick_cases() -> list[Case]:
    """The CI form: a few dozen seed cases across every kind, and a few mutations."""
    seeds = seed_cases()
    picked: dict[str, list[Case]] = {}
    for c in seeds:
        if c.kind == "resources":
            continue
        picked.setdefault(c.kind, [])
        if len(picked[c.kind]) < 2:
            picked[c.kind].append(c)
    return [c for group in picked.values() for c in group] + mutation_cases(4, seed=15)


def case_files(cases: list[Case]) -> list[Path]:
    """Paths the cases write (for a report)."""
    return sorted({Path(p) for c in cases for p in c.files})
