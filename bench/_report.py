"""Where benchmarks write their Markdown reports."""

from __future__ import annotations

from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def write_report(name: str, lines: list[str], command: str, path: Path | None = None) -> Path:
    """Write ``path`` (default ``bench/results/<name>.md``: the lines plus the command),
    atomically, and print it."""
    text = "\n".join([*lines, "", f"Command: `{command}`", ""])
    path = Path(path) if path is not None else RESULTS / f"{name}.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    tmp.replace(path)
    print(text)
    return path
