# OPT-IIS with every grounding program on Gurobi, the paper's solver (optional: `pip install
# 'tamp-grounder-opt[gurobi]'`, whose size-limited licence holds programs of up to 2,000
# variables and rows): `tamp solve PROBLEM --pipeline opt-iis-gurobi.yaml`. Gurobi settles the
# hard guesses itself, so CP-SAT decides none (decide: null). Measured against the default in
# docs/notebook.md ("The default against Gurobi, whole groundings").
task_planner: {name: smt}
grounder:     {name: opt, options: {solver: gurobi, decide: null}}
feedback:     iis
motion:       {name: planar}
