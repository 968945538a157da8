"""``tamp new KIND NAME``: a new plugin distribution to start from, installable as it is.

What it writes is what the tutorial builds by hand (docs/write-a-grounder.md): a
``pyproject.toml`` with the ``tamp_core`` entry point, the plugin hook declaring the plugin
API, one component with a typed options model (``Grounder[Options]``), a pipeline YAML that
uses it, and tests written with the testing kit, all of which pass as generated (and type-check
under ``mypy --strict``). The files come from ``templates/``, with ``{{key}}`` filled in.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from tamp_core.errors import InputError
from tamp_core.files import output_dir, write_text
from tamp_core.hookspecs import PLUGIN_API_VERSION


@dataclass(frozen=True)
class Kind:
    """One kind of plugin ``tamp new`` writes."""

    role: str
    """The registry's role (``tamp plugins``'s first column)."""
    label: str
    """What it is called in prose."""
    suffix: str
    """Of the distribution, module and class names: ``tamp-NAME-SUFFIX``."""
    file: str
    """The module the component lives in."""


KINDS = {
    "grounder": Kind("grounder", "grounder", "grounder", "grounder"),
    "motion": Kind("motion", "motion backend", "backend", "backend"),
    "task-planner": Kind("task_planner", "task planner", "planner", "planner"),
}
"""What ``tamp new`` writes, by the ``KIND`` it takes (DESIGN.md's command line)."""

NAME = re.compile(r"^[a-z][a-z0-9]*(-[a-z0-9]+)*$")
MAX_NAME = 40
SOURCE = "tamp new"


def new_plugin(kind: str, name: str, out: Path | None = None) -> list[Path]:
    """Write the distribution of a ``kind`` plugin whose component is ``name`` into ``out``
    (default: ``./tamp-NAME-SUFFIX``: grounder, backend, planner), which must not exist or be empty; the files written.

    Bad input (an unknown kind, a name that cannot be a component's and a module's, a shipped
    name, a folder in use) is an :class:`InputError` naming the argument."""
    spec = _kind(kind)
    _check_name(spec, name)
    values = _values(kind, spec, name)
    root = out if out is not None else Path(values["dist"])
    _check_empty(root)
    output_dir(root, SOURCE, "--out")
    written = []
    for template, target in _files(spec, values).items():
        path = root / target
        output_dir(path.parent, SOURCE, "--out")
        write_text(path, _fill(_template(template), values))
        written.append(path)
    return written


def _kind(kind: str) -> Kind:
    if kind not in KINDS:
        raise InputError(SOURCE, "KIND", f"unknown kind {kind!r}; choose one of {', '.join(KINDS)}")
    return KINDS[kind]


def _check_name(spec: Kind, name: str) -> None:
    """A name a pipeline can write and a Python module can be made of; never a shipped one,
    which a bare name would always mean (docs/plugins.md, "Names and clashes")."""
    from tamp_core.plugins import PROVIDERS

    if len(name) > MAX_NAME or not NAME.match(name):
        raise InputError(
            SOURCE,
            "NAME",
            f"{name!r} is no component name: lower-case letters and digits, words joined by "
            f"'-', a letter first, at most {MAX_NAME} characters (e.g. my-lattice)",
        )
    if (spec.role, name) in PROVIDERS:
        dist = PROVIDERS[(spec.role, name)][0]
        raise InputError(
            SOURCE,
            "NAME",
            f"{name!r} is the shipped {spec.label} of {dist}, which the bare name always means: "
            "choose another",
        )


def _values(kind: str, spec: Kind, name: str) -> dict[str, str]:
    words = name.split("-")
    camel = "".join(w.capitalize() for w in words)
    return {
        "kind": kind,
        "name": name,
        "label": spec.label,
        "dist": f"tamp-{name}-{spec.suffix}",
        "module": f"tamp_{'_'.join(words)}_{spec.suffix}",
        "file": spec.file,
        "Camel": camel,
        "cls": f"{camel}{spec.suffix.capitalize()}",
        "api": PLUGIN_API_VERSION,
    }


def _check_empty(root: Path) -> None:
    if root.is_symlink() or (root.exists() and (not root.is_dir() or any(root.iterdir()))):
        raise InputError(
            SOURCE, "--out", f"{root} already exists: name a new or empty folder with --out DIR"
        )


def _files(spec: Kind, values: dict[str, str]) -> dict[str, str]:
    """Template -> the path it is written to, inside the distribution's folder."""
    module = values["module"]
    return {
        "common/pyproject.toml.tmpl": "pyproject.toml",
        "common/README.md.tmpl": "README.md",
        "common/__init__.py.tmpl": f"{module}/__init__.py",
        "common/py.typed.tmpl": f"{module}/py.typed",
        f"{spec.role}/component.py.tmpl": f"{module}/{spec.file}.py",
        f"{spec.role}/pipeline.yaml.tmpl": f"{values['name']}.yaml",
        f"{spec.role}/test.py.tmpl": f"tests/test_{module}.py",
    }


def _template(name: str) -> str:
    return resources.files(__package__).joinpath("templates", name).read_text(encoding="utf-8")


def _fill(text: str, values: dict[str, str]) -> str:
    """``{{key}}`` replaced by its value; a key without one is a bug in the templates."""

    def value(match: re.Match[str]) -> str:
        return values[match.group(1)]

    return re.sub(r"\{\{(\w+)\}\}", value, text)
