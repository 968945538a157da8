"""The type check of ``make test``: ``mypy --strict`` (the ``[tool.mypy]`` of pyproject.toml)
over its files and over the Python code blocks of the docs.

A reader pastes a page's code blocks into one file, in order (the motion backend's test uses
the backend above it), so each page's blocks are written, joined, to one module under
``build/typecheck/`` and checked with the rest. A block is left out when the line before its
fence is ``<!-- typecheck: skip -->`` (an outline of an interface, not code to run) or when it
only includes a file (``--8<-- "path"``), which mypy checks where it lives.

    python tools/typecheck.py            # exit status: mypy's
"""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
OUT = ROOT / "build" / "typecheck"
SKIP = "<!-- typecheck: skip -->"
FENCE = re.compile(r"^```python\n(.*?)^```", re.MULTILINE | re.DOTALL)
INCLUDE = re.compile(r'^\s*--8<-- ".*"\s*$')


def page_blocks(text: str) -> list[str]:
    """The page's Python blocks a reader would run, in order."""
    blocks = []
    for match in FENCE.finditer(text):
        before = text[: match.start()].rstrip("\n").rsplit("\n", 1)[-1]
        body = match.group(1)
        lines = [line for line in body.splitlines() if line.strip()]
        if before.strip() == SKIP or all(INCLUDE.match(line) for line in lines):
            continue
        blocks.append(body)
    return blocks


def module_name(page: Path) -> str:
    """``write-a-motion-backend.md`` -> ``docs_write_a_motion_backend``: importable, unique."""
    return "docs_" + re.sub(r"\W", "_", page.stem)


def write_modules(docs: Path = DOCS, out: Path = OUT) -> list[Path]:
    """One module per page that has blocks; the modules of pages gone since are removed."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for page in sorted(docs.glob("*.md")):
        blocks = page_blocks(page.read_text(encoding="utf-8"))
        if not blocks:
            continue
        path = out / f"{module_name(page)}.py"
        header = f"# The Python code blocks of docs/{page.name}, in order (tools/typecheck.py).\n"
        path.write_text(header + "\n\n".join(blocks), encoding="utf-8")
        written.append(path)
    for stale in set(out.glob("docs_*.py")) - set(written):
        stale.unlink()
    return written


def configured_files(pyproject: Path = ROOT / "pyproject.toml") -> list[str]:
    """``[tool.mypy] files``: mypy reads it only when it is given no file of its own."""
    config = tomllib.loads(pyproject.read_text(encoding="utf-8"))
    files: list[str] = config["tool"]["mypy"]["files"]
    return files


def main() -> int:
    blocks = [str(p.relative_to(ROOT)) for p in write_modules()]
    command = [sys.executable, "-m", "mypy", *configured_files(), *blocks]
    return subprocess.run(command, cwd=ROOT).returncode


if __name__ == "__main__":
    sys.exit(main())
