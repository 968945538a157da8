"""The docs say what the code does: the pipeline reference names every key, and the example
code of "Write a motion backend" runs."""

from __future__ import annotations

import re
import types
from pathlib import Path

from tamp_core.pipeline import BUILTIN, ComponentRef, PipelineSpec

DOCS = Path(__file__).parents[1] / "docs"


def _code_blocks(page: str, language: str = "python") -> list[str]:
    text = (DOCS / page).read_text()
    return re.findall(rf"^```{language}\n(.*?)^```", text, re.MULTILINE | re.DOTALL)


def test_the_pipeline_reference_names_every_key():
    text = (DOCS / "pipelines.md").read_text()
    for key in [*PipelineSpec.model_fields, *ComponentRef.model_fields]:
        assert f"| `{key}` |" in text, key
    assert "<!-- tamp:pipelines -->" in text  # the built-in table comes from BUILTIN itself
    assert BUILTIN


def test_the_motion_backend_example_solves_and_validates(tamp_problem):
    """The page's backend, and its test, as a reader would paste them."""
    _, backend, test = _code_blocks("write-a-motion-backend.md")
    module = types.ModuleType("margin_backend")
    exec(compile(backend, "write-a-motion-backend.md", "exec"), module.__dict__)
    scope = dict(module.__dict__)
    exec(compile(test, "write-a-motion-backend.md", "exec"), scope)
    scope["test_the_margin_backend_solves_op_problems"](tamp_problem)


def test_the_motion_backend_example_enforces_its_margin():
    """A grasp that every rule allows fails only once the margin reaches the table's edge."""
    from tamp_core import GroundedStep, World
    from tamp_core.testing import corpus

    _, backend, _ = _code_blocks("write-a-motion-backend.md")
    module = types.ModuleType("margin_backend")
    exec(compile(backend, "write-a-motion-backend.md", "exec"), module.__dict__)
    case = next(c for c in corpus() if c.name == "clear")
    cls = module.MarginBackend
    hand = (0.45, 0.0, 0.0)  # the centre of the table: 0.3 m from its edges
    step = GroundedStep(0, "pick(target)", "target", "grasp", "start", hand, hand)
    world = World.initial(case.problem)
    for margin, fails in ((0.29, False), (0.31, True)):
        backend_ = cls(case.problem, case.task, cls.Options(margin_m=margin), 0)
        failure = backend_.check_step(world, step)
        assert (failure is not None) == fails
    assert "300 mm from the table's edge" in failure.reason


def test_every_included_snippet_names_a_file_that_exists():
    """``--8<-- "path"`` lines (pymdownx.snippets) are exact, and their files are there: a
    mangled line would show as text in place of the code it stands for."""
    root = DOCS.parent
    for page in sorted(DOCS.glob("*.md")):
        for line in page.read_text().splitlines():
            if "8<" not in line or "[start:" in line or "[end:" in line:
                continue
            match = re.fullmatch(r'--8<-- "([^":]+)(?::[a-z]+)?"', line)
            assert match, f"{page.name}: {line!r}"
            assert (root / match[1]).is_file(), f"{page.name}: {match[1]}"


def _api_names() -> set[str]:
    """The names docs/api.md documents: each ``::: path``'s last part, and the names in the
    ``members:`` lists under a module's directive."""
    text = (DOCS / "api.md").read_text()
    names = {path.rsplit(".", 1)[-1] for path in re.findall(r"^::: ([\w.]+)", text, re.M)}
    for block in re.findall(r"^\s+members:\s*\[(.*?)\]", text, re.M):
        names |= {n.strip() for n in block.split(",")}
    for block in re.findall(r"^\s+members:\n((?:\s+- \w+\n)+)", text, re.M):
        names |= set(re.findall(r"- (\w+)", block))
    return names


def test_every_public_name_is_in_the_api_reference():
    import tamp_core

    missing = set(tamp_core.__all__) - {"__version__"} - _api_names()
    assert not missing, sorted(missing)


def test_the_api_reference_lists_the_fields_of_the_models():
    """Plan, Stats, PipelineSpec and Problem are shown with their members, not without."""
    text = (DOCS / "api.md").read_text()
    for path in ("plan.Plan", "plan.Stats", "pipeline.PipelineSpec", "model.problem.Problem"):
        directive = re.search(rf"^::: tamp_core\.{re.escape(path)}\n((?:    .*\n)*)", text, re.M)
        assert directive is not None, path
        assert "members: false" not in directive.group(1), path


BUILT = ("<!-- tamp:options", "<!-- tamp:pipelines", "<!-- tamp:help", "--8<--", "\n::: ")


def test_a_page_completed_when_built_says_so_at_its_top_and_the_site_drops_it():
    import mkdocs_hooks

    for page in sorted(DOCS.glob("*.md")):
        text = page.read_text()
        if not any(marker in text for marker in BUILT):
            continue
        lines = text.splitlines()
        assert lines[2].startswith("<!-- tamp:unbuilt --> "), page.name
        assert "mkdocs serve" in lines[2], page.name
        top = "\n".join(lines[:4]) + "\n"  # the title, the note, and the blank lines around it
        assert mkdocs_hooks.on_page_markdown(top) == f"{lines[0]}\n\n", page.name
