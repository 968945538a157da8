"""The benchmark's front page: ``DIR/index.html``, the Table I table and the plots, each row
linking to HTML viewers of its plans.

The plans are those :mod:`tamp_core.bench.plans` keeps (``DIR/plans/SUITE/METHOD/seed-N.json``).
Each row links to the viewers (:mod:`tamp_core.viz.viewer`) of its first
:data:`VIEWERS_PER_CELL` solved seeds, written into ``DIR/viewers/``. Not one per run: a viewer
carries its own copy of three.js (~0.8 MB), and a Table I benchmark has 1,200 runs. Every
saved plan stays in ``plans/`` (``tamp show PROBLEM PLAN --html FILE`` draws any of them; the
problem is ``tamp generate`` of the suite's family with the run's seed). The page embeds the
plots as data, so the file can be opened on its own; the viewers are beside it.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

from tamp_core.bench.plans import PLANS, plan_path, slug
from tamp_core.files import write_text

VIEWERS = "viewers"
INDEX = "index.html"
VIEWERS_PER_CELL = 3
"""Viewers written per (suite, method): its lowest solved seeds."""
STYLE = """
body { font: 14px system-ui, sans-serif; margin: 24px; color: #222; }
table { border-collapse: collapse; margin: 12px 0; }
th, td { border: 1px solid #c9c2b0; padding: 3px 7px; text-align: right; white-space: nowrap; }
th { background: #f3eee2; }
td:nth-child(-n+3), th:nth-child(-n+3) { text-align: left; }
tr.paper td { color: #666; background: #faf8f3; }
figure { margin: 16px 0; } img { max-width: 100%; }
"""


def viewer_path(out: Path, suite: str, method: str, trial: int) -> Path:
    return out / VIEWERS / slug(suite) / slug(method) / f"seed-{trial}.html"


def write_index(out: Path, records: list[dict], plots: list[Path]) -> Path:
    """Write ``out/index.html`` (and the viewers its rows link to) from all records."""
    from tamp_core.bench.table import seeds_note, table_markdown
    from tamp_core.viz.viewer import ViewerUnavailable

    try:
        links, missing = write_viewers(out, records), ""
    except ViewerUnavailable as err:  # three.js is not built here: the table all the same
        links, missing = {}, f"<p>No viewers: {html.escape(str(err))}</p>\n"
    rows = _table_rows(table_markdown(records), links, out)
    note = html.escape(seeds_note(records).strip())
    page = [
        "<!doctype html>\n<html lang='en'>\n<head>\n<meta charset='utf-8'>\n",
        f"<title>tamp bench: {html.escape(out.name)}</title>\n<style>{STYLE}</style>\n</head>\n",
        f"<body>\n<h1>tamp bench: {html.escape(out.name)}</h1>\n",
        f"<p>{len(records)} runs (<code>runs.jsonl</code>; the same table as <code>table.md</code>",
        "). Times in seconds over solved runs; each row links to viewers of its first solved ",
        f"seeds, and every solved run's plan is in <code>{PLANS}/</code>.</p>\n",
        missing,
        rows,
        f"<p>{note}</p>\n" if note else "",
        "".join(_figure(p) for p in plots),
        "</body>\n</html>\n",
    ]
    path = out / INDEX
    write_text(path, "".join(page))
    return path


def write_viewers(out: Path, records: list[dict]) -> dict[tuple[str, str], list[tuple[int, Path]]]:
    """The viewers of each (suite, method)'s first solved seeds with a saved plan, written
    unless already newer than their plan; their paths by cell."""
    cells: dict[tuple[str, str], list[int]] = {}
    for r in sorted(records, key=lambda r: r["trial"]):
        key = (r["suite"], r["method"])
        kept = plan_path(out, *key, r["trial"]).is_file()
        if (
            r.get("status") == "solved"
            and kept
            and len(cells.setdefault(key, [])) < VIEWERS_PER_CELL
        ):
            cells[key].append(r["trial"])
    links: dict[tuple[str, str], list[tuple[int, Path]]] = {}
    for (suite, method), trials in cells.items():
        for trial in trials:
            viewer = viewer_path(out, suite, method, trial)
            plan = plan_path(out, suite, method, trial)
            if not viewer.is_file() or viewer.stat().st_mtime < plan.stat().st_mtime:
                _write_viewer(suite, method, trial, plan, viewer)
            links.setdefault((suite, method), []).append((trial, viewer))
    return links


def _write_viewer(suite: str, method: str, trial: int, plan_file: Path, viewer: Path) -> None:
    from tamp_core.bench.runner import trial_problem
    from tamp_core.pipeline import load_pipeline
    from tamp_core.plan import load_plan
    from tamp_core.plugins import load_registry
    from tamp_core.viz.viewer import plan_arm, write_viewer

    registry = load_registry()
    problem = trial_problem(suite, trial, registry)
    plan = load_plan(plan_file)
    motion = load_pipeline(method, registry)[0].motion
    arm, _ = plan_arm(problem, plan, motion, registry, method, str(plan_file))
    viewer.parent.mkdir(parents=True, exist_ok=True)
    write_viewer(problem, plan, viewer, arm)


def _table_rows(markdown: str, links: dict, out: Path) -> str:
    """The markdown table of :func:`table_markdown` as HTML, with a column of viewer links."""
    lines = [line.strip().strip("|").split("|") for line in markdown.strip().splitlines()]
    header, body = lines[0], lines[2:]
    cells = "".join(f"<th>{html.escape(c.strip())}</th>" for c in header)
    rows = [f"<tr>{cells}<th>Plans</th></tr>"]
    for row in body:
        values = [c.strip() for c in row]
        suite, method, source = values[:3]
        tds = "".join(f"<td>{html.escape(v)}</td>" for v in values)
        found = links.get((suite, method), []) if source == "ours" else []
        viewers = " ".join(
            f"<a href='{html.escape(p.relative_to(out).as_posix())}'>seed {t}</a>" for t, p in found
        )
        rows.append(f"<tr class='{html.escape(source)}'>{tds}<td>{viewers}</td></tr>")
    return "<table>\n" + "\n".join(rows) + "\n</table>\n"


def _figure(path: Path) -> str:
    from tamp_core.bench.plots import CAPTIONS

    data = base64.b64encode(path.read_bytes()).decode("ascii")
    caption = html.escape(CAPTIONS.get(path.name, path.name))
    return (
        f"<figure><img alt='{caption}' src='data:image/png;base64,{data}'>"
        f"<figcaption>{caption}</figcaption></figure>\n"
    )
