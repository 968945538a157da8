"""The grid grounder's tests, written with tamp-core's testing kit (tamp_core.testing).

The fixtures ``tamp_registry`` and ``tamp_problem`` come from the kit's pytest plugin, which
tamp-core installs: nothing to import or configure. The annotations (``ProblemFactory`` is what
``tamp_problem`` gives) let ``mypy --strict`` check the tests as it checks the grounder.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from tamp_grid_grounder.grounder import MAX_POINTS, GridGrounder, GridOptions

from tamp_core import InputError, Registry, load_problem
from tamp_core.testing import ProblemFactory, check_grounder, corpus, solve_and_validate

PIPELINE = Path(__file__).parents[1] / "grid.yaml"


def test_it_keeps_the_grounder_contract() -> None:
    """Over the kit's corpus of feasible and infeasible skeletons (boxes, cylinders, stacks)."""
    report = check_grounder(GridGrounder)
    print(report)  # each case's status, shown with pytest -s


def test_it_is_installed_as_a_plugin(tamp_registry: Registry) -> None:
    entry = tamp_registry.entry("grounder", "grid")
    assert entry.cls is GridGrounder
    assert entry.distribution == "tamp-grid-grounder" and entry.entry_point == "grid"


@pytest.mark.parametrize(("size", "seed"), [(3, 0), (4, 7)])
def test_it_solves_op_problems_with_its_pipeline(
    tamp_problem: ProblemFactory, size: int, seed: int
) -> None:
    """``tamp solve`` with grid.yaml: solved, and the independent validator agrees."""
    plan = solve_and_validate(tamp_problem("op", size, seed), str(PIPELINE))
    assert plan.pipeline == "grid" and (plan.stats.makespan or 0) >= 2 * size


def test_a_bad_option_is_an_error_naming_it(tamp_problem: ProblemFactory, tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(PIPELINE.read_text().replace("spacing: 0.04", "spacing: -1"))
    with pytest.raises(InputError, match=r"grounder\.options\.spacing: .*greater than 0"):
        solve_and_validate(tamp_problem("op", 3, 0), str(bad))


REGION_SCENE = """
name: region-obstacle
domain: op
table: {center: [0.45, 0.0], size: [0.6, 0.6]}
robot: {base: [0.0, 0.0, 0.0]}
hand:
  grasp_depth: 0.02
  primitives:
  - {name: finger-left, type: box, center: [-0.0485, 0.0], size: [0.012, 0.022]}
  - {name: finger-right, type: box, center: [0.0485, 0.0], size: [0.012, 0.022]}
  - {name: palm, type: box, center: [0.0, 0.0], size: [0.14, 0.065], bottom: 0.055}
objects:
- {name: target, shape: {type: box, size: [0.04, 0.04, 0.04]}, start: [0.45, -0.15, 0.0]}
- {name: wall, shape: {type: box, size: [0.06, 0.06, 0.03]}, start: [0.46, 0.12, 0.0], movable: false}
goals:
- {object: target, region: {center: [0.45, 0.12], size: [0.2, 0.1]}}
"""


def test_it_places_at_a_region_goal_clear_of_a_fixed_obstacle(tmp_path: Path) -> None:
    """The region's centre is in the fixed ``wall``: the grid points beside it are tried."""
    path = tmp_path / "region.yaml"
    path.write_text(REGION_SCENE)
    plan = solve_and_validate(load_problem(path), str(PIPELINE))
    x, y, _ = plan.actions[-1].object_pose
    assert 0.37 <= x <= 0.53 and 0.09 <= y <= 0.15  # 20 mm inside the region
    assert not (0.43 - 0.02 < x < 0.49 + 0.02)  # beside the wall, not in it


@pytest.mark.parametrize("spacing", [0.0003, 1e-300])
def test_a_grid_too_fine_for_the_table_is_an_error_naming_the_option(
    tmp_path: Path, spacing: float
) -> None:
    """At most MAX_POINTS grid points over the table: ``spacing: 0.0003`` ran 15 s past a 5 s
    timeout and ``1e-300`` took 18 GB. The finest spacing allowed is accepted."""
    import math

    case = corpus()[0]  # a problem and its grounded task; the limit depends on its table only
    problem = case.problem
    (w, d) = problem.table.size
    finest = GridOptions(spacing=math.sqrt(w * d / MAX_POINTS) * (1 + 1e-9))
    assert len(GridGrounder(problem, case.task, finest, 0)._grid()) <= MAX_POINTS
    bad = tmp_path / "fine.yaml"
    bad.write_text(PIPELINE.read_text().replace("spacing: 0.04", f"spacing: {spacing!r}"))
    with pytest.raises(InputError, match=r"grounder\.options\.spacing: .* at most 100,000"):
        solve_and_validate(problem, str(bad))
