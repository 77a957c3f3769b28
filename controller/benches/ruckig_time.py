#!/usr/bin/env python3
"""Calculation time of Ruckig Community (the `ruckig` PyPI wheel) on fixture-format cases.

Reads cases (tests/fixtures/otg/cases.jsonl format) on stdin and prints, per joint count,
the median and the maximum over the cases of each case's minimum of 5 `calculate()` calls,
in µs. The time includes the Python binding's call overhead, which favours us in a
comparison. Pair it with `controller otg-eval --time` in the same session:

    pip install ruckig==0.19.4
    python3 controller/benches/ruckig_time.py < tests/fixtures/otg/cases.jsonl
    target/release/controller otg-eval --time < tests/fixtures/otg/cases.jsonl \
        | python3 controller/benches/ruckig_time.py --ours
"""
import json
import statistics
import sys
import time
from collections import defaultdict


def table(per_dof):
    for dofs in sorted(per_dof):
        v = sorted(per_dof[dofs])
        print(f"{dofs:2d} DoF: {len(v):4d} cases, p50 {statistics.median(v):7.2f} us, max {v[-1]:7.2f} us")


def ours():
    """Summarize `otg-eval --time` result lines read on stdin (cases from argv[2])."""
    dofs = {}
    with open(sys.argv[2] if len(sys.argv) > 2 else "tests/fixtures/otg/cases.jsonl") as f:
        for line in f:
            c = json.loads(line)
            dofs[c["id"]] = c["dofs"]
    per_dof = defaultdict(list)
    for line in sys.stdin:
        r = json.loads(line)
        if r.get("calc_us") is not None:
            per_dof[dofs[r["id"]]].append(r["calc_us"])
    table(per_dof)


def main():
    from ruckig import InputParameter, Ruckig, Trajectory

    per_dof = defaultdict(list)
    for line in sys.stdin:
        c = json.loads(line)
        n = c["dofs"]
        inp = InputParameter(n)
        inp.current_position = c["p0"]
        inp.current_velocity = c["v0"]
        inp.current_acceleration = c["a0"]
        inp.target_position = c["p1"]
        inp.target_velocity = c["v1"]
        inp.target_acceleration = c["a1"]
        inp.max_velocity = c["vmax"]
        inp.max_acceleration = c["amax"]
        inp.max_jerk = c["jmax"]
        otg = Ruckig(n)
        traj = Trajectory(n)
        best = float("inf")
        for _ in range(5):
            t0 = time.perf_counter_ns()
            try:
                otg.calculate(inp, traj)
            except Exception:  # Ruckig's failures (exact-boundary targets) are timed too
                pass
            best = min(best, (time.perf_counter_ns() - t0) / 1e3)
        per_dof[n].append(best)
    table(per_dof)


if __name__ == "__main__":
    ours() if "--ours" in sys.argv else main()
