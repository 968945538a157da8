"""The grid grounder's tests, written with tamp-core's testing kit (tamp_core.testing).

The fixtures ``tamp_registry`` and ``tamp_problem`` come from the kit's pytest plugin, which
tamp-core installs: nothing to import or configure.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from tamp_grid_grounder.grounder import GridGrounder

from tamp_core import InputError
from tamp_core.testing import check_grounder, solve_and_validate

PIPELINE = Path(__file__).parents[1] / "grid.yaml"


def test_it_keeps_the_grounder_contract():
    """Over the kit's corpus of feasible and infeasible skeletons (boxes, cylinders, stacks)."""
    report = check_grounder(GridGrounder)
    print(report)  # each case's status, shown with pytest -s


def test_it_is_installed_as_a_plugin(tamp_registry):
    entry = tamp_registry.entry("grounder", "grid")
    assert entry.cls is GridGrounder
    assert entry.distribution == "tamp-grid-grounder" and entry.entry_point == "grid"


@pytest.mark.parametrize(("size", "seed"), [(3, 0), (4, 7)])
def test_it_solves_op_problems_with_its_pipeline(tamp_problem, size, seed):
    """``tamp solve`` with grid.yaml: solved, and the independent validator agrees."""
    plan = solve_and_validate(tamp_problem("op", size, seed), str(PIPELINE))
    assert plan.pipeline == "grid" and plan.stats.makespan >= 2 * size


def test_a_bad_option_is_an_error_naming_it(tamp_problem, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(PIPELINE.read_text().replace("spacing: 0.04", "spacing: -1"))
    with pytest.raises(InputError, match=r"grounder\.options\.spacing: .*greater than 0"):
        solve_and_validate(tamp_problem("op", 3, 0), str(bad))
