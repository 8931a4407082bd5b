"""What a campaign writes beside its runs: the manifest's git record (re-running into
committed results is not a dirty tree) and figure file names."""

from __future__ import annotations

import subprocess

from harness.runner import REPO_ROOT, git_commit


def test_output_directory_is_left_out_of_the_dirty_check(tmp_path):
    clone = tmp_path / "clone"
    subprocess.run(["git", "init", "-q", str(clone)], check=True)
    (clone / "results" / "c").mkdir(parents=True)
    (clone / "results" / "c" / "t.csv").write_text("a\n")
    (clone / "code.py").write_text("x = 1\n")
    git = ["git", "-C", str(clone), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "c"], check=True)
    (clone / "results" / "c" / "t.csv").write_text("b\n")   # the campaign rewrote its table
    import harness.runner as runner
    saved = runner.REPO_ROOT
    runner.REPO_ROOT = clone
    try:
        info = git_commit(clone / "results" / "c")
        assert info["dirty"] is False and info["changed"] == []
        assert git_commit()["dirty"] is True          # without the exclusion it is dirty
        (clone / "code.py").write_text("x = 2\n")     # a code change is always dirty
        info = git_commit(clone / "results" / "c")
        assert info["dirty"] is True and info["changed"] == ["code.py"]
    finally:
        runner.REPO_ROOT = saved
    assert runner.REPO_ROOT == REPO_ROOT


def test_figure_names_keep_dots_of_workload_names(tmp_path):
    """A-x0.25 and A-x0.5 must not both become A-x0.png."""
    from harness.figures import _save, plt

    paths = []
    for name in ("porto-A-x0.25-service", "porto-A-x0.5-service"):
        fig, _ = plt.subplots()
        paths += _save(fig, tmp_path / name)
    assert sorted(p.name for p in paths) == [
        "porto-A-x0.25-service.pdf", "porto-A-x0.25-service.png",
        "porto-A-x0.5-service.pdf", "porto-A-x0.5-service.png"]
    assert all(p.is_file() for p in paths)


def test_simulator_id_changes_with_the_input_schemas(tmp_path, monkeypatch):
    """The schemas hold the radio's defaults and are compiled into the program: editing
    one is a new simulator (new run keys), like editing its C++."""
    from harness import plan
    a, b = tmp_path / "run-schema.json", tmp_path / "scene-schema.json"
    a.write_text('{"x": 1}')
    b.write_text('{"y": 1}')
    monkeypatch.setattr(plan, "INPUT_SCHEMAS", (a, b))
    before = plan.simulator_id("/prefix")
    assert plan.simulator_id("/prefix") == before
    a.write_text('{"x": 2}')
    assert plan.simulator_id("/prefix") != before
