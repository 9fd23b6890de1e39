"""``glide execute --follow``: acting on ``glide live`` updates, from a file complete or growing.

A simulated tower-3 demo is replayed by ``glide live``; its updates (ending in the end
record ``glide live`` writes, or cut short and ended by a bare line ``end``) are followed by ``glide execute --follow``
on the dry-run backend: steps are committed in order, once each, and by the end they
are the final plan's steps. The same updates appended by a thread while following give
the same commitments. A malformed line, a step the task lacks, a missing file and a
physics backend and a committed step out of the robot's reach end in one line and exit 1.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import pytest
from support.paths import DOMAINS
from typer.testing import CliRunner

from glide_plan.cli.app import app
from glide_plan.execution.follow import Follower, follow_updates, parse_update, task_steps
from glide_plan.execution.targets import targets_of_steps
from glide_plan.task.loading import load_task

TOWER3 = DOMAINS / "tower" / "problems" / "tower-3.pddl"


@pytest.fixture(scope="module")
def live_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str]]:
    """The updates of a replayed live run (ending in its end record), the final plan's steps."""
    folder = tmp_path_factory.mktemp("follow")
    demo, out, grounded = folder / "demo", folder / "updates.jsonl", folder / "live.json"
    runner = CliRunner()
    done = runner.invoke(
        app,
        ["simulate", "-p", str(TOWER3), "--out", str(demo), "--seed", "4",
         "--table-radius", "0.6"],
    )  # fmt: skip
    assert done.exit_code == 0, done.output
    done = runner.invoke(
        app,
        ["live", "-p", str(TOWER3), "--replay", str(demo), "--out", str(out),
         "--grounded", str(grounded)],
    )  # fmt: skip
    assert done.exit_code == 0, done.output
    final = json.loads(grounded.read_text())["plan"]["steps"]
    return out, [f"({s['action']} {s['object']} {s['location']})" for s in final]


def _follow(*args: str) -> tuple[int, str, str]:
    done = CliRunner().invoke(app, ["execute", "-p", str(TOWER3), *args])
    return done.exit_code, done.stdout, done.stderr


def test_a_complete_file_commits_the_final_plan_in_order(
    live_run: tuple[Path, list[str]], tmp_path: Path
) -> None:
    updates, final_steps = live_run
    out = tmp_path / "targets.json"
    code, stdout, stderr = _follow(
        "--follow", str(updates), "--threshold", "0.8", "--out", str(out)
    )
    assert code == 0, stderr
    lines = stdout.splitlines()
    assert [line.split(" at t=")[0] for line in lines] == [
        f"step {i:2d} {text}" for i, text in enumerate(final_steps)
    ]
    # commitments come as the person works: not all at the end of the stream
    times = [float(line.split(" at t=")[1].split(" s")[0]) for line in lines]
    assert times == sorted(times) and times[0] < times[-1]
    plan = json.loads(out.read_text())
    assert [t["step_text"] for t in plan["targets"]] == final_steps  # one pick or place each
    assert [t["step"] for t in plan["targets"]] == list(range(len(final_steps)))
    assert f"{len(final_steps)} steps committed, {len(final_steps)} targets" in stderr
    # the tower: each place on the one before, one cube higher
    places = [t for t in plan["targets"] if t["kind"] == "place"]
    assert [t["level"] for t in places] == [0, 1, 2]


def test_a_file_grown_while_following_gives_the_same_commitments(
    live_run: tuple[Path, list[str]], tmp_path: Path
) -> None:
    updates, final_steps = live_run
    lines = updates.read_text().splitlines(keepends=True)
    growing = tmp_path / "growing.jsonl"

    def write() -> None:
        with growing.open("w") as f:
            for k, line in enumerate(lines):
                f.write(line)
                f.flush()
                if k % 50 == 0:
                    time.sleep(0.02)

    task = load_task(None, TOWER3)
    steps = task_steps(task)
    writer = threading.Thread(target=write)
    writer.start()
    seen: list[int] = []
    follower = follow_updates(
        growing,
        steps,
        threshold=0.8,
        idle_timeout_s=5.0,
        sizes={"*": 0.065},
        on_commit=lambda c: seen.append(c.step),
        poll_s=0.005,
        plan_set=task.plan_set,
    )
    writer.join()
    assert seen == list(range(len(final_steps)))
    assert [c.text for c in follower.commits] == final_steps
    whole = follow_updates(
        updates, steps, threshold=0.8, sizes={"*": 0.065}, plan_set=task.plan_set
    )
    assert [(c.step, c.t_s, c.line) for c in follower.commits] == [
        (c.step, c.t_s, c.line) for c in whole.commits
    ]


def test_at_the_end_a_plan_only_one_way_completes_is_completed(
    live_run: tuple[Path, list[str]], tmp_path: Path
) -> None:
    updates, final_steps = live_run
    # the stream ends while the last look is not yet reported: the plan so far has five
    # steps, and only one step completes a tower-3 plan after them
    short = [
        line
        for line in updates.read_text().splitlines()[:-1]
        if len(json.loads(line)["prefix"]) < len(final_steps)
    ]
    cut = tmp_path / "short.jsonl"
    cut.write_text("\n".join([*short, "end"]) + "\n")
    code, stdout, stderr = _follow("--follow", str(cut), "--threshold", "0.8")
    assert code == 0, stderr
    lines = stdout.splitlines()[: len(final_steps)]
    assert [line.split(" at t=")[0] for line in lines] == [
        f"step {i:2d} {text}" for i, text in enumerate(final_steps)
    ]
    assert lines[-1].split(": ")[0].endswith("(end)")


def test_a_revised_step_is_reported_once_and_not_undone(live_run: tuple[Path, list[str]]) -> None:
    updates, _ = live_run
    steps = task_steps(load_task(None, TOWER3))
    follower = Follower(steps, 0.5, lambda g, i: targets_of_steps(g, i, None, {"*": 0.065}))
    raw = [json.loads(line) for line in updates.read_text().splitlines()[:-1]]
    later = next(u for u in raw if u["step"] >= 1 and u["step_p"] >= 0.5)
    follower.feed(parse_update(json.dumps(later), 1, "u.jsonl"), "u.jsonl")
    assert [c.step for c in follower.commits] == [0]
    # another plan's start, with the step after it under way and sure
    revised = {
        **later,
        "step": 1,
        "step_p": 0.99,
        "prefix": ["(pick red-1 table)", "(place red-1 building-area)"],
    }
    for n in (2, 3):
        follower.feed(parse_update(json.dumps(revised), n, "u.jsonl"), "u.jsonl")
    assert follower.warnings == [
        f"warning: step 0 (pick blue-1 table) was acted on at t={later['t_s']:g} s; the plan "
        "so far now has (pick red-1 table) there (line 2)"
    ]
    assert [c.text for c in follower.commits] == ["(pick blue-1 table)"]  # nothing after it
    assert follower.finish() == []
    assert follower.warnings[-1] == (
        "warning: steps 1 and after not acted on: the plan so far at the end (line 3) "
        "revises steps already acted on"
    )


@pytest.mark.parametrize(
    ("second", "message"),
    [
        ("{not json", "updates.jsonl: line 2: not a JSON update"),
        ('{"t_s": 1.0}', "updates.jsonl: line 2: no field 'step'"),
        ("UNKNOWN", "updates.jsonl: line 2: step '(pick purple-9 table)' is no step of the task"),
        ("NAN", "updates.jsonl: line 2: t_s must be finite and step_p a probability (0 to 1)"),
        (
            "NOPLAN",
            "updates.jsonl: line 2: no plan of the task starts with the plan so far "
            "((pick blue-1 table) (pick red-1 table))",
        ),
        ('{"end": true, "t_s": 1.0}', "updates.jsonl: line 2: end record without 'plan'"),
        (
            '{"end": true, "t_s": 1.0, "plan": ["(pick purple-9 table)"], "instances": []}',
            "updates.jsonl: line 2: step '(pick purple-9 table)' is no step of the task",
        ),
        (
            '{"end": true, "t_s": 1.0, "plan": [], "plan_p": 2, "instances": []}',
            "updates.jsonl: line 2: the end record's t_s must be finite and plan_p a",
        ),
    ],
)
def test_bad_lines_end_in_one_line(
    live_run: tuple[Path, list[str]], tmp_path: Path, second: str, message: str
) -> None:
    first = live_run[0].read_text().splitlines()[0]
    raw = json.loads(first)
    if second == "UNKNOWN":
        second = json.dumps({**raw, "prefix": ["(pick purple-9 table)"]})
    elif second == "NOPLAN":
        second = json.dumps({**raw, "prefix": ["(pick blue-1 table)", "(pick red-1 table)"]})
    elif second == "NAN":
        second = json.dumps({**raw, "t_s": float("nan")})
    bad = tmp_path / "updates.jsonl"
    bad.write_text(f"{first}\n{second}\nend\n")
    out = tmp_path / "targets.json"
    code, _, stderr = _follow("--follow", str(bad), "--out", str(out))
    assert code == 1
    assert stderr.count("\n") == 1 and message in stderr
    assert not out.exists()  # nothing half-written


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--follow", "MISSING", "--idle-timeout", "0.1"], "no such file after waiting 0.1 s"),
        (["--follow", "UPDATES", "--backend", "pybullet"], "--follow runs on --backend dry-run"),
        (["--follow", "UPDATES", "GROUNDED.json"], "--follow reads glide live's updates"),
        (
            ["--follow", "UPDATES", "--strict", "--max-sigma", "0.01"],
            "step 0 (pick blue-1 table): instance 'blue-1' is too uncertain to act on",
        ),
        (
            ["--follow", "UPDATES", "--table-pose", "3,0,0.7,180"],
            "step 0 (pick blue-1 table): the pick target of 'blue-1' is 3.14 m from the arm's",
        ),
    ],
)
def test_options_are_checked(
    live_run: tuple[Path, list[str]], tmp_path: Path, args: list[str], message: str
) -> None:
    names = {"MISSING": str(tmp_path / "none.jsonl"), "UPDATES": str(live_run[0])}
    code, _, stderr = _follow(*(names.get(a, a) for a in args))
    assert code == 1
    assert stderr.count("\n") == 1 and message in stderr


def test_without_end_the_steps_not_yet_done_stay_undone(
    live_run: tuple[Path, list[str]], tmp_path: Path
) -> None:
    updates, final_steps = live_run
    open_ended = tmp_path / "open.jsonl"
    open_ended.write_text("\n".join(updates.read_text().splitlines()[:-1]) + "\n")
    task = load_task(None, TOWER3)
    follower = follow_updates(
        open_ended,
        task_steps(task),
        threshold=0.8,
        idle_timeout_s=0.1,
        sizes={"*": 0.065},
        plan_set=task.plan_set,
    )
    done = [c.text for c in follower.commits]
    assert 0 < len(done) < len(final_steps)  # the last step has no later one under way
    assert done == final_steps[: len(done)]
    assert not any(c.at_end for c in follower.commits)


def test_the_end_record_commits_the_rest_of_the_final_plan(
    live_run: tuple[Path, list[str]], tmp_path: Path
) -> None:
    updates, final_steps = live_run
    lines = updates.read_text().splitlines()
    end = json.loads(lines[-1])
    assert end["end"] is True and end["plan"] == final_steps
    # the stream cut where the plan so far had two steps, then the end record
    short = [line for line in lines[:-1] if len(json.loads(line)["prefix"]) <= 2]
    # the final instances, moved 1 cm, so that the targets show which ones were used
    moved = {**end, "instances": [
        {**i, "mean_m": [i["mean_m"][0] + 0.01, i["mean_m"][1]]} for i in end["instances"]
    ]}  # fmt: skip
    cut = tmp_path / "cut.jsonl"
    cut.write_text("\n".join([*short, json.dumps(moved), "not read: following stops"]) + "\n")
    task = load_task(None, TOWER3)
    follower = follow_updates(
        cut, task_steps(task), threshold=0.8, sizes={"*": 0.065}, plan_set=task.plan_set
    )
    assert [c.text for c in follower.commits] == final_steps
    at_end = [c for c in follower.commits if c.at_end]
    assert at_end and all(c.line == len(short) + 1 for c in at_end)
    assert at_end[-1].t_s == end["t_s"]
    # a pick at the end record is at its instance's (moved) mean, in the table frame
    means = {i["name"]: i["mean_m"] for i in moved["instances"]}
    pick = next(c for c in at_end if c.text.startswith("(pick"))
    target = pick.targets[0]
    name = target.object
    assert target.pose.pose.position.x == pytest.approx(means[name][0], abs=1e-9)
