"""``python -m tamp_grounder_opt.compare``: the documented name of the comparison of solvers on
exported programs, which lives with the tools (:mod:`tamp_grounder_opt.tools.compare`)."""

from __future__ import annotations

import sys

from tamp_grounder_opt.tools.compare import main

if __name__ == "__main__":
    sys.exit(main())
