"""Where benchmarks write their Markdown reports."""

from __future__ import annotations

from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def write_report(name: str, lines: list[str], command: str) -> Path:
    """Write ``bench/results/<name>.md`` (the lines plus the command) and print it."""
    text = "\n".join([*lines, "", f"Command: `{command}`", ""])
    path = RESULTS / f"{name}.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    print(text)
    return path
