"""The distribution as a user gets it: the README's Python example, its version, and a wheel
installed non-editably into a fresh virtual environment running the main job from another
folder."""

from __future__ import annotations

import importlib.metadata
import re
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest
from support.paths import ROOT


def readme_python_example() -> str:
    """The first ```python block under the README's "Python API" heading."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## Python API", 1)[1].split("\n## ", 1)[0]
    found = re.search(r"```python\n(.*?)```", section, re.S)
    assert found, "no python block in the README's Python API section"
    return found.group(1)


def test_the_readme_python_example_runs_verbatim(tmp_path: Path) -> None:
    for name in ("domains", "examples"):
        (tmp_path / name).symlink_to(ROOT / name)
    script = tmp_path / "example.py"
    script.write_text(readme_python_example())
    done = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("1 plan of 10 steps\n")
    assert re.search(r"^building-area +x = [+-]\d\.\d{3} m", done.stdout, re.M)
    assert done.stdout.rstrip().endswith("10 targets, not executed")
    assert (tmp_path / "out" / "api" / "grounded.json").is_file()
    assert (tmp_path / "out" / "api" / "grounded.png").is_file()


def test_glide_version_is_the_installed_distributions() -> None:
    # one version source: glide_plan.__version__, which setuptools writes into the
    # distribution's metadata (an environment installed before a version change needs
    # the package installed again: pip install -e .)
    done = subprocess.run(
        [sys.executable, "-m", "glide_plan", "--version"],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    )
    assert done.stdout == f"glide {importlib.metadata.version('glide')}\n"


def test_a_wheel_installed_elsewhere_runs_the_main_job(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the fresh environment must import the wheel, not a source tree on PYTHONPATH
    monkeypatch.delenv("PYTHONPATH", raising=False)
    wheels = tmp_path / "wheels"
    built = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(wheels),
            str(ROOT),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    if built.returncode != 0 and "No module named" in built.stderr:
        pytest.skip(f"cannot build a wheel here: {built.stderr.strip().splitlines()[-1]}")
    assert built.returncode == 0, built.stderr
    (wheel,) = wheels.glob("glide-*.whl")
    env_dir = tmp_path / "env"
    venv.create(env_dir, with_pip=False)
    python = env_dir / "bin" / "python"
    site = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    )
    # the dependencies come from this environment (appended to the path, after the new
    # environment's own site-packages, where the wheel goes), not from the network
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    installed = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "-q",
            "--target",
            str(site),
            str(wheel),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert installed.returncode == 0, installed.stderr
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    probe = subprocess.run(
        [
            str(python),
            "-c",
            "import glide_plan, glide_plan.execution.backends.pybullet_sim; print(glide_plan.__file__)",
        ],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        check=False,
    )
    assert probe.returncode == 0, probe.stderr
    assert Path(probe.stdout.strip()).is_relative_to(site)  # the wheel, not the source tree
    # the wheel's metadata carries the version glide --version prints
    version = subprocess.run(
        [
            str(python),
            "-c",
            "import importlib.metadata as m, glide_plan; "
            "print(m.version('glide'), glide_plan.__version__)",
        ],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert wheel.name.startswith(f"glide-{version[0]}-")
    assert version[0] == version[1]
    printed = subprocess.run(
        [str(python), "-m", "glide_plan", "--version"],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert printed == f"glide {version[0]}\n"
    domains = subprocess.run(
        [str(python), "-m", "glide_plan", "domains"],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    tower = Path(re.search(r"^tower: (\S+)", domains, re.M).group(1))  # type: ignore[union-attr]
    assert tower.is_relative_to(site)
    example = tower.parent.parent / "examples" / "tower-5" / "fixations.csv"
    done = subprocess.run(
        [
            str(python),
            "-m",
            "glide_plan",
            "ground",
            str(example),
            "-p",
            str(tower / "problems" / "tower-5.pddl"),
            "--table-radius",
            "0.6",
            "--out",
            "out/grounded.json",
            "--figure",
            "out/grounded.png",
        ],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert (elsewhere / "out" / "grounded.json").is_file()
    executed = subprocess.run(
        [str(python), "-m", "glide_plan", "execute", "out/grounded.json", "--out", "-"],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        check=False,
    )
    assert executed.returncode == 0, executed.stderr
    # every module of the source tree is in the wheel
    source = {
        p.relative_to(ROOT).as_posix()
        for pkg in ("glide_plan", "grounding", "perception")
        for p in (ROOT / pkg).rglob("*.py")
    }
    shipped = {
        p.relative_to(site).as_posix()
        for p in site.rglob("*.py")
        if p.parts[len(site.parts)] in ("glide_plan", "grounding", "perception")
    }
    assert source <= shipped, sorted(source - shipped)
