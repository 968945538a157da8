"""MkDocs hooks: tables the docs take from the code, so they never drift from it.

A page writes a marker line and the build replaces it:

- ``<!-- tamp:options ROLE NAME -->``: the options of an installed component (type, default,
  meaning), as ``tamp plugins --verbose`` shows them;
- ``<!-- tamp:pipelines -->``: the built-in pipelines and the components they name;
- ``<!-- tamp:help COMMAND -->``: ``tamp COMMAND --help``;
- ``<!-- tamp:unbuilt --> text``: a line for readers of the Markdown file alone (that the page
  is meant to be read built), dropped from the site.

A marker naming something that does not exist fails the build.
"""

from __future__ import annotations

import re

MARKER = re.compile(r"^<!-- tamp:(?P<what>[a-z]+)(?P<args>(?: [^ \n]+)*) -->$", re.MULTILINE)


UNBUILT = re.compile(r"^<!-- tamp:unbuilt -->.*\n+", re.MULTILINE)


def on_page_markdown(markdown: str, **_: object) -> str:
    markdown = UNBUILT.sub("", markdown)
    return MARKER.sub(lambda m: _render(m["what"], m["args"].split()), markdown)


def _render(what: str, args: list[str]) -> str:
    if what == "options":
        return _options(*args)
    if what == "pipelines":
        return _pipelines()
    if what == "help":
        return _help(*args)
    raise ValueError(f"unknown docs marker tamp:{what}")


def _options(role: str, name: str) -> str:
    from tamp_core.catalog import option_rows
    from tamp_core.plugins import load_registry

    entry = load_registry().entry(role, name, "mkdocs", "docs marker")
    rows = option_rows(entry.cls.Options)
    if not rows:
        return f"`{name}` takes no options."
    lines = ["| option | type | default | meaning |", "|---|---|---|---|"]
    for option, kind, default, description in rows:
        kind = kind.replace("|", "\\|")
        lines.append(f"| `{option}` | `{kind}` | `{default}` | {description} |")
    return "\n".join(lines)


def _pipelines() -> str:
    from tamp_core.pipeline import BUILTIN, PipelineSpec

    def ref(component) -> str:
        if component is None:
            return ""
        options = ", ".join(f"{k}: {v}" for k, v in component.options.items())
        return f"`{component.name}`" + (f" ({options})" if options else "")

    lines = [
        "| name | task planner | grounder | fallback grounder | feedback | motion |",
        "|---|---|---|---|---|---|",
    ]
    for name, data in BUILTIN.items():
        spec = PipelineSpec.model_validate(data)
        cells = [ref(spec.task_planner), ref(spec.grounder), ref(spec.fallback_grounder)]
        cells += [f"`{spec.feedback}`", ref(spec.motion)]
        lines.append(f"| `{name}` | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _help(*command: str) -> str:
    import argparse

    from tamp_core.cli import _parser

    parser = _parser()
    for word in command:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[word]
    parser.prog = " ".join(["tamp", *command])
    return "```\n" + parser.format_help().rstrip() + "\n```"
