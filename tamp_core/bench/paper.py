"""Table I of the paper (Quintero-Peña et al.), for side-by-side comparison.

Per (suite, method): total time mean and std over successful runs (s), percentage of time in
task planning, grounding, IIS and motion planning, makespan mean and std, end-effector
displacement mean and std (m), success rate (%). ``None`` where the paper prints "-".
50 trials per row, 1000 s timeout, Gurobi 9.5, on the authors' machine.
"""

from __future__ import annotations

from typing import NamedTuple


class PaperRow(NamedTuple):
    total: tuple[float, float] | None
    tp: float | None
    gd: float | None
    iis: float | None
    mp: float | None
    makespan: tuple[float, float] | None
    ee: tuple[float, float] | None
    success: float


_FAIL = PaperRow(None, None, None, None, None, None, None, 0.0)

TABLE_I: dict[tuple[str, str], PaperRow] = {
    ("op-3", "smp1"): PaperRow((9.31, 38.46), 87, None, None, 13, (7.76, 2.01), (1.89, 0.80), 100),
    ("op-3", "smp2"): PaperRow((9.65, 37.31), 86, None, None, 14, (7.52, 2.00), (1.80, 0.56), 100),
    ("op-3", "opt"): PaperRow((0.19, 0.07), 79, 9, None, 13, (6.0, 0.0), (1.37, 0.12), 100),
    ("op-3", "opt-iis"): PaperRow((0.21, 0.01), 60, 6, 29, 5, (6.0, 0.0), (1.37, 0.10), 100),
    ("op-4", "smp1"): PaperRow((24.05, 45.25), 92, None, None, 8, (10.08, 2.20), (2.29, 0.81), 98),
    ("op-4", "smp2"): PaperRow((23.01, 37.67), 91, None, None, 9, (10.24, 2.03), (2.23, 0.52), 98),
    ("op-4", "opt"): PaperRow((0.81, 0.19), 84, 8, None, 8, (8.0, 0.0), (1.55, 0.55), 100),
    ("op-4", "opt-iis"): PaperRow((0.71, 0.02), 63, 5, 29, 2, (8.0, 0.0), (1.52, 0.24), 100),
    ("op-5", "smp1"): PaperRow(
        (253.14, 232.17), 79, None, None, 21, (10.62, 0.94), (3.46, 3.77), 58
    ),
    ("op-5", "smp2"): PaperRow(
        (256.11, 194.38), 74, None, None, 26, (10.73, 0.98), (2.56, 0.84), 44
    ),
    ("op-5", "opt"): PaperRow((6.29, 3.63), 92, 4, None, 4, (10.0, 0.0), (2.02, 2.51), 100),
    ("op-5", "opt-iis"): PaperRow((2.08, 0.04), 72, 5, 23, 1, (10.0, 0.0), (1.74, 0.48), 100),
    ("op-6", "smp1"): _FAIL,
    ("op-6", "smp2"): _FAIL,
    ("op-6", "opt"): PaperRow((124.49, 100.72), 93, 2, None, 6, (12.0, 0.0), (2.33, 1.10), 96),
    ("op-6", "opt-iis"): PaperRow((6.72, 0.97), 83, 3, 15, 0, (12.0, 0.0), (2.34, 1.92), 100),
    ("op-7", "smp1"): _FAIL,
    ("op-7", "smp2"): _FAIL,
    ("op-7", "opt"): PaperRow((301.80, 299.32), 95, 1, None, 4, (14.0, 0.0), (4.60, 2.41), 4),
    ("op-7", "opt-iis"): PaperRow((19.98, 3.75), 89, 2, 9, 0, (14.0, 0.0), (4.13, 4.58), 100),
    ("op-8", "smp1"): _FAIL,
    ("op-8", "smp2"): _FAIL,
    ("op-8", "opt"): _FAIL,
    ("op-8", "opt-iis"): PaperRow((62.90, 13.88), 93, 1, 6, 0, (16.0, 0.0), (4.90, 4.65), 98),
    ("op-9", "smp1"): _FAIL,
    ("op-9", "smp2"): _FAIL,
    ("op-9", "opt"): _FAIL,
    ("op-9", "opt-iis"): PaperRow((144.43, 41.29), 95, 1, 3, 0, (18.0, 0.0), (6.22, 4.95), 94),
    ("chess", "smp1"): _FAIL,
    ("chess", "smp2"): _FAIL,
    ("chess", "opt"): PaperRow((490.24, 198.55), 100, 0, None, 0, (16.0, 0.0), (5.44, 0.83), 18),
    ("chess", "opt-iis"): PaperRow((456.44, 206.40), 98, 0, 2, 0, (17.04, 1.09), (5.49, 1.28), 96),
    ("tower", "smp1"): _FAIL,
    ("tower", "smp2"): _FAIL,
    ("tower", "opt"): _FAIL,
    ("tower", "opt-iis"): PaperRow((11.51, 2.37), 93, 1, 6, 0, (14.0, 0.0), (3.60, 2.17), 96),
}
