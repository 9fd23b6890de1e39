"""``glide live``: a replayed, followed or piped stream, its update lines, its final plan.

A simulated tower-3 demo replayed at full speed writes one JSON line per update and,
at the end, the grounded plan ``glide ground`` writes for the same file; the same
rows piped on stdin or followed in a file give the same updates. Bad sources, rows
and options end in one line and exit 1.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from support.cli import run_glide
from support.paths import DOMAINS
from typer.testing import CliRunner

from glide_plan.cli.app import app
from perception.errors import InputFileError
from perception.fixations.stream import follow_rows, line_rows, replay_rows

TOWER3 = DOMAINS / "tower" / "problems" / "tower-3.pddl"


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("live") / "demo"
    done = run_glide(
        "simulate", "-p", TOWER3, "--out", folder, "--seed", "4", "--table-radius", "0.6",
        "--glances", "2", "--distractors", "3",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return folder


@pytest.fixture(scope="module")
def replayed(demo: Path) -> tuple[Path, Path, str]:
    """The demo replayed at full speed: its updates, its grounded plan, the summary line."""
    out, grounded = demo.parent / "updates.jsonl", demo.parent / "live.json"
    done = run_glide("live", "-p", TOWER3, "--replay", demo, "--out", out, "--grounded", grounded)
    assert done.returncode == 0, done.stderr
    return out, grounded, done.stderr


def _lines(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_replay_writes_updates_and_the_grounded_plan(
    demo: Path, replayed: tuple[Path, Path, str], tmp_path: Path
) -> None:
    out, grounded, stderr = replayed
    updates = _lines(out)
    assert f"{len(updates)} updates" in stderr
    first, last = updates[0], updates[-1]
    assert set(first) == {
        "t_s", "at_s", "step", "step_text", "step_p", "prefix", "instances", "next_target",
        "compute_ms",
    }  # fmt: skip
    assert all(u["t_s"] >= u["at_s"] for u in updates)
    final = json.loads(grounded.read_text())
    final_steps = [f"({s['action']} {s['object']} {s['location']})" for s in final["plan"]["steps"]]
    # every reported prefix is a plan's start; by the stream's end the step under way is
    # the last step or, while the last look is still open, the one before it
    assert all(len(u["prefix"]) == u["step"] + 1 for u in updates)
    assert last["prefix"] == final_steps[: len(last["prefix"])]
    assert last["step"] in (len(final_steps) - 2, len(final_steps) - 1)
    offline = tmp_path / "ground.json"
    done = run_glide(
        "ground", demo / "fixations.csv", "-p", TOWER3, "--table-radius", "0.6", "--out", offline
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(grounded.read_text()) == json.loads(offline.read_text())


@pytest.mark.slow  # two more live runs of the demo (about 2.5 s)
def test_stdin_and_follow_give_the_replayed_updates(
    demo: Path, replayed: tuple[Path, Path, str], tmp_path: Path
) -> None:
    rows = (demo / "fixations.csv").read_text()
    piped = tmp_path / "stdin.jsonl"
    done = CliRunner().invoke(
        app,
        ["live", "-p", str(TOWER3), "--stdin", "--table-radius", "0.6", "--out", str(piped)],
        input=rows + "end\n",
    )
    assert done.exit_code == 0, done.output
    followed_csv = tmp_path / "growing.csv"
    followed_csv.write_text(rows + "end\n")  # written before: the end marker stops it
    followed = tmp_path / "follow.jsonl"
    done2 = run_glide(
        "live", "-p", TOWER3, "--follow", followed_csv, "--table-radius", "0.6",
        "--out", followed,
    )  # fmt: skip
    assert done2.returncode == 0, done2.stderr

    def steps(path: Path) -> list[tuple[object, ...]]:
        return [(u["t_s"], u["step"], u["step_text"], tuple(u["prefix"])) for u in _lines(path)]

    assert steps(piped) == steps(replayed[0]) == steps(followed)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ([], "give one source: --replay FILE_OR_DEMO, --follow FILE or --stdin"),
        (["--stdin", "--replay", "x.csv"], "give one source"),
        (["--stdin", "--speed", "1.0"], "--speed applies to --replay"),
        (["--replay", "DEMO", "--speed", "fast"], "--speed must be 'max' or a pace"),
    ],
)
def test_options_are_checked(demo: Path, tmp_path: Path, args: list[str], message: str) -> None:
    args = [str(demo) if a == "DEMO" else a for a in args]
    done = run_glide(
        "live", "-p", TOWER3, "--out", tmp_path / "u.jsonl", "--table-radius", "0.6", *args
    )
    assert done.returncode == 1
    assert done.stderr.count("\n") == 1 and message in done.stderr


def test_bad_rows_and_models_end_in_one_line(tmp_path: Path) -> None:
    out = tmp_path / "u.jsonl"
    done = CliRunner().invoke(
        app,
        ["live", "-p", str(TOWER3), "--stdin", "--table-radius", "0.6", "--out", str(out)],
        input="t,x,y\n0.0,0.1,0.1\n0.1,zero,0.1\n",
    )
    assert done.exit_code == 1
    assert "glide: <stdin>: line 3: not numbers: '0.1,zero,0.1'" in done.stderr
    params = tmp_path / "paper.json"
    params.write_text(json.dumps({"segmentation": {"glances": None}}))
    done = CliRunner().invoke(
        app,
        ["live", "-p", str(TOWER3), "--stdin", "--table-radius", "0.6", "--out", str(out),
         "--params", str(params)],
        input="t,x,y\n",
    )  # fmt: skip
    assert done.exit_code == 1
    assert "segmentation.glances is null: online grounding needs glance segments" in done.stderr
    grounded = tmp_path / "g.json"
    done = CliRunner().invoke(
        app,
        ["live", "-p", str(TOWER3), "--stdin", "--table-radius", "0.6", "--out", str(out),
         "--grounded", str(grounded)],
        input="t,x,y\n0.0,0.1,0.1\n0.1,0.1,0.1\n",
    )  # fmt: skip
    assert done.exit_code == 1 and "only 2 usable fixations for 11 segments" in done.stderr
    assert not grounded.exists()  # nothing half-written


def test_sources_pace_and_stop(tmp_path: Path) -> None:
    csv_file = tmp_path / "f.csv"
    csv_file.write_text("t,x,y,label\n10.0,0.1,0.2,0\n10.5,,0.2,0\n12.0,0.3,0.4,1\n")
    now = [0.0]
    waits: list[float] = []

    def sleep(s: float) -> None:
        waits.append(round(s, 6))
        now[0] += s

    rows = list(replay_rows(csv_file, 2.0, sleep=sleep, clock=lambda: now[0]))
    assert rows[0] == (10.0, 0.1, 0.2) and rows[2] == (12.0, 0.3, 0.4)
    assert waits == [0.25, 0.75]  # half the recording's time at speed 2
    assert list(line_rows(["0,0.1,0.2\n", "\n", "end\n", "1,2,3\n"])) == [(0.0, 0.1, 0.2)]
    # a followed file without an end marker stops when idle
    ticks = iter(range(1000))
    got = list(
        follow_rows(
            csv_file, 0.5, poll_s=0.1, sleep=lambda s: None, clock=lambda: next(ticks) * 0.1
        )
    )
    assert len(got) == 3
    with pytest.raises(InputFileError, match=r"line 1: the header must name the columns t,x,y"):
        list(replay_rows(_headerless(tmp_path)))
    with pytest.raises(InputFileError, match=r"no such file after waiting 0.5 s"):
        list(
            follow_rows(
                tmp_path / "none.csv", 0.5, sleep=lambda s: None, clock=lambda: next(ticks) * 0.1
            )
        )


def _headerless(tmp_path: Path) -> Path:
    path = tmp_path / "headerless.csv"
    path.write_text("0,0.1,0.2\n")
    return path


def test_a_beam_follows_a_task_and_ends_as_ground_with_the_beam(tmp_path: Path) -> None:
    sort5 = DOMAINS / "sort" / "problems" / "sort-5.pddl"
    demo = tmp_path / "demo"
    done = run_glide("simulate", "-p", sort5, "--out", demo, "--seed", "3", "--glances", "2")
    assert done.returncode == 0, done.stderr
    live_json, ground_json = tmp_path / "live.json", tmp_path / "ground.json"
    done = run_glide(
        "live", "-p", sort5, "--replay", demo, "--out", tmp_path / "u.jsonl", "--beam", "1",
        "--grounded", live_json,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    done = run_glide(
        "ground", demo / "fixations.csv", "-p", sort5, "--table-radius", "0.6", "--beam", "1",
        "--out", ground_json,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    live, ground = json.loads(live_json.read_text()), json.loads(ground_json.read_text())
    assert live["method"] == ground["method"]  # both record the beam
    for part in ("plan", "instances", "posterior"):
        assert live[part] == ground[part], part
    assert live["posterior"]["approximate"]
