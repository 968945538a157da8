# OPT-IIS with the last program of each skeleton (the proof of the optimum) handed to OR-Tools
# CP-SAT, every other program on HiGHS: `tamp solve PROBLEM --pipeline opt-iis-cpsat-proof.yaml`.
# Box problems only (CP-SAT takes the L1 objective); measured against the default in
# docs/notebook.md ("`proof_solver: cpsat` over whole suites").
task_planner: {name: smt}
grounder:     {name: opt, options: {proof_solver: cpsat}}
feedback:     iis
motion:       {name: planar}
