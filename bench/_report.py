"""Where benchmarks write their Markdown reports."""

from __future__ import annotations

from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def write_report(name: str, lines: list[str], command: str, path: Path | None = None) -> Path:
    """Write ``path`` (default ``bench/results/<name>.md``: the lines plus the command),
    atomically, and print it."""
    text = "\n".join([*lines, "", f"Command: `{command}`", ""])
    path = Path(path) if path is not None else RESULTS / f"{name}.md"
    from harness.atomic import write_text_atomic
    write_text_atomic(path, text)
    print(text)
    return path
