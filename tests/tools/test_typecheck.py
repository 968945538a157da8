"""``tools/typecheck.py``: the docs' code blocks become modules that mypy checks with the rest."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parents[2]


def _tool():
    """The script as a module (``tools/`` is no package: it is run from a checkout)."""
    spec = importlib.util.spec_from_file_location("typecheck", ROOT / "tools/typecheck.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


PAGE = """# A page

<!-- typecheck: skip -->
```python
class Outline(Base): ...
```

Some text.

```python
--8<-- "examples/grid-grounder/tamp_grid_grounder/__init__.py"
```

```python
def half(x: float) -> float:
    return x / 2
```

```python
wrong: str = half(1.0)
```
"""


def test_a_pages_blocks_are_joined_in_order_without_outlines_or_includes():
    assert _tool().page_blocks(PAGE) == [
        "def half(x: float) -> float:\n    return x / 2\n",
        "wrong: str = half(1.0)\n",
    ]


def test_a_type_error_in_a_code_block_fails_the_check(tmp_path: Path):
    """The module of a page is checked as mypy --strict checks the rest: the later block's
    use of the earlier one's function is an error, on its line of the module."""
    tool = _tool()
    docs, out = tmp_path / "docs", tmp_path / "out"
    docs.mkdir()
    (docs / "a-page.md").write_text(PAGE)
    (docs / "no-code.md").write_text("# Nothing to run\n")
    (out_stale := out / "docs_gone.py").parent.mkdir()
    out_stale.write_text("x = 1\n")
    [module] = tool.write_modules(docs, out)
    assert module.name == "docs_a_page.py" and not out_stale.exists()
    command = [sys.executable, "-m", "mypy", "--strict", "--no-error-summary", module.name]
    command += ["--cache-dir", str(tmp_path / "cache")]
    run = subprocess.run(command, cwd=out, capture_output=True, text=True)
    assert run.returncode == 1
    assert "docs_a_page.py:6: error: Incompatible types in assignment" in run.stdout, run.stdout


def test_every_file_the_check_names_exists():
    files = _tool().configured_files()
    assert "tamp_core" in files and "examples/grid-grounder" in files
    assert all((ROOT / f).exists() for f in files), files
