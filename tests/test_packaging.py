"""pip install . and pip install -e . of a copy of the working tree, offline
(--no-deps --no-build-isolation: the .venv's setuptools, wheel and packages),
then the packages import from the install and the vtopa console script runs."""

from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from simkit import REPO

#: What a fresh clone has that pip reads: the packaging files and the packages.
SOURCES = ["pyproject.toml", "README.md", "run_experiments.py", "harness", "optimizer", "scenes", "vision"]
PACKAGES = ["harness", "optimizer", "scenes", "vision"]


def copy_sources(dest: Path) -> Path:
    """The project's files as a clone has them (no build/, no caches, no .venv)."""
    dest.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in SOURCES:
        src = REPO / name
        (shutil.copytree(src, dest / name, ignore=ignore) if src.is_dir() else shutil.copy2(src, dest / name))
    return dest


def pip(*args: str, python: str = sys.executable) -> None:
    proc = subprocess.run([sys.executable, "-m", "pip", "--python", python, "install", "-q", "--no-deps",
                           "--no-build-isolation", "--no-index", *args], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def check_install(python: str, script: Path, where: Path, env: dict[str, str], cwd: Path) -> None:
    """Every package imports from ``where``, with its data; ``vtopa --help`` answers."""
    code = ("import json, harness, optimizer, scenes, vision, run_experiments, harness.api, harness.cli\n"
            "from scenes import load_scene\n"
            "from pathlib import Path\n"
            f"for m in (harness, optimizer, scenes, vision, run_experiments):\n"
            f"    assert Path(m.__file__).resolve().is_relative_to({str(where.resolve())!r}), m.__file__\n"
            "load_scene(Path(scenes.__file__).parent / 'porto.json')\n"
            "assert (Path(optimizer.__file__).parent / 'data' / 'airtime-calibration.json').is_file()\n"
            "assert (Path(scenes.__file__).parent / 'scene-schema.json').is_file()\n"
            "print('ok')\n")
    proc = subprocess.run([python, "-c", code], capture_output=True, text=True, cwd=cwd, env=env)
    assert proc.stdout.strip() == "ok", proc.stdout + proc.stderr
    for args, expect in ((["--help"], "export DIR"), (["run", "--help"], "usage: ./vtopa run"),
                         (["export", "--help"], "--format"), (["nonsense"], "unknown command")):
        proc = subprocess.run([str(script), *args], capture_output=True, text=True, cwd=cwd, env=env)
        assert expect in proc.stdout + proc.stderr, (args, proc.stdout + proc.stderr)


def test_pip_install_puts_packages_data_and_the_vtopa_command_in_place(tmp_path):
    src = copy_sources(tmp_path / "clone")
    target = tmp_path / "site"
    pip("--target", str(target), str(src))
    assert {p.name for p in target.iterdir()} >= {*PACKAGES, "run_experiments.py", "bin"}
    assert not (target / "campaigns").exists() and not (target / "tests").exists()
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": str(target), "HOME": str(tmp_path)}
    check_install(sys.executable, target / "bin" / "vtopa", target, env, cwd=tmp_path)
    # ns-3 is not pip's: a simulation says where it comes from.
    spec = REPO / "examples" / "porto-run.json"
    proc = subprocess.run([str(target / "bin" / "vtopa"), "simulate", str(spec)], capture_output=True,
                          text=True, cwd=tmp_path, env=env)
    assert proc.returncode == 1 and "./setup.sh" in proc.stderr and "not built" in proc.stderr


def test_pip_install_editable_imports_from_the_clone(tmp_path):
    src = copy_sources(tmp_path / "clone")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", "--system-site-packages", str(venv)], check=True)
    python = venv / "bin" / "python"
    # The new environment sees the project's pinned packages (and setuptools) through a .pth.
    purelib = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             capture_output=True, text=True, check=True).stdout.strip()
    Path(purelib, "project-venv.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    pip("-e", str(src), python=str(python))
    env = {"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "HOME": str(tmp_path)}
    check_install(str(python), venv / "bin" / "vtopa", src, env, cwd=tmp_path)
    # Editable: a change in the clone is what runs.
    (src / "harness" / "cli.py").write_text((src / "harness" / "cli.py").read_text()
                                             .replace("a campaign of ns-3 runs", "EDITED"))
    proc = subprocess.run([str(venv / "bin" / "vtopa"), "help"], capture_output=True, text=True, env=env)
    assert "EDITED" in proc.stdout


@pytest.mark.parametrize("flag", ["help", "--help"])
def test_vtopa_help_answers_without_set_up(flag, tmp_path):
    """./vtopa help lists every command without running ./setup.sh: a copy of the
    script with no setup.sh beside it still answers."""
    script = tmp_path / "vtopa"
    shutil.copy2(REPO / "vtopa", script)
    proc = subprocess.run([str(script), flag], capture_output=True, text=True, timeout=10)
    assert proc.returncode == 0, proc.stderr
    for command in ("run", "simulate", "optimize", "vision", "calibrate", "export", "report", "test", "bench"):
        assert f"./vtopa {command}" in proc.stdout, command
