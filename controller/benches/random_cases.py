#!/usr/bin/env python3
"""Seeded random state-to-state cases beyond the fixtures, and their comparison with Ruckig.

    python3 controller/benches/random_cases.py gen --seed 23 --count 1000000 > /tmp/r.jsonl
    target/release/controller otg-eval < /tmp/r.jsonl > /tmp/o.jsonl
    python3 controller/benches/random_cases.py compare /tmp/r.jsonl /tmp/o.jsonl

`gen` writes cases in the fixtures' format (1–3 joints by default, `--max-dofs` up to 10).
States are at, near and inside the limits, and moves range from 3 down to 3e-8. The sample
step is long (100 s), so `otg-eval` checks the final state but not the sampled limits; set
`--sample-dt 0.001` on a subset to check those too. `compare` needs the `ruckig` wheel
(`pip install ruckig==0.19.4`). It reports every case Ruckig solves that we do not, the
duration ratio on the cases that need no brake pre-phase (Ruckig's brake is not time-optimal,
so those are left out), the cases that are longer or shorter than Ruckig's by more than 1e-6,
and our final-state errors above 1e-8 / 1e-8 / 1e-10. docs/otg.md has the figures.
"""
import argparse
import json
import random
import sys


def gen(a):
    rng = random.Random(a.seed)
    for i in range(a.count):
        n = rng.randint(1, a.max_dofs)
        lim = lambda lo, hi: [rng.uniform(lo, hi) for _ in range(n)]
        vmax, amax, jmax = lim(0.1, 5), lim(0.1, 20), lim(0.5, 1000)
        c = {"id": i, "kind": "random", "dofs": n, "p0": [], "v0": [], "a0": [], "p1": [],
             "v1": [], "a1": [], "vmax": vmax, "amax": amax, "jmax": jmax,
             "sample_dt": a.sample_dt}

        def state(limit):
            r = rng.random()
            if r < 0.2:
                return 0.0
            if r < 0.4:
                return rng.choice([-1, 1]) * limit * rng.choice([1, 1, 0.999, 0.9])
            return rng.uniform(-1, 1) * limit

        for k in range(n):
            p0 = rng.uniform(-3, 3)
            c["p0"].append(p0)
            c["p1"].append(p0 + rng.choice([1, 0.1, 0.01, 1e-3, 1e-5, 1e-8]) * rng.uniform(-3, 3))
            for key, L in (("v0", vmax[k]), ("a0", amax[k]), ("v1", vmax[k]), ("a1", amax[k])):
                c[key].append(state(L))
        print(json.dumps(c))


def needs_brake(c):
    for k in range(c["dofs"]):
        v0, a0, j = c["v0"][k], c["a0"][k], c["jmax"][k]
        vm, am = c["vmax"][k], c["amax"][k]
        s = v0 + a0 * abs(a0) / (2 * j)
        if abs(s) > vm * (1 + 1e-12) or abs(a0) > am * (1 + 1e-12) or abs(v0) > vm * (1 + 1e-12):
            return True
    return False


def compare(a):
    from ruckig import InputParameter, Result, Ruckig, Trajectory

    ours = {}
    with open(a.results) as f:
        for line in f:
            r = json.loads(line)
            ours[r["id"]] = r
    n = solved = 0
    we_fail, longer, shorter, bad_final, ratios = [], [], [], [], []
    only_ours = 0
    with open(a.cases) as f:
        for line in f:
            c = json.loads(line)
            d = c["dofs"]
            inp = InputParameter(d)
            inp.current_position, inp.current_velocity = c["p0"], c["v0"]
            inp.current_acceleration = c["a0"]
            inp.target_position, inp.target_velocity = c["p1"], c["v1"]
            inp.target_acceleration = c["a1"]
            inp.max_velocity, inp.max_acceleration, inp.max_jerk = c["vmax"], c["amax"], c["jmax"]
            tr = Trajectory(d)
            try:
                res = Ruckig(d).calculate(inp, tr)
            except Exception:
                res = None
            n += 1
            o = ours[c["id"]]
            ok = o.get("result") in ("Working", "Finished")
            if ok:
                fe = o["final_error"]
                if fe["p"] > 1e-8 or fe["v"] > 1e-8 or fe["a"] > 1e-10:
                    bad_final.append((fe["p"], c["id"]))
            if res not in (Result.Working, Result.Finished):
                only_ours += ok
                continue
            solved += 1
            if not ok:
                we_fail.append(c["id"])
                continue
            if needs_brake(c) or tr.duration <= 0:
                continue
            q = o["duration"] / tr.duration
            ratios.append(q)
            if q > 1 + 1e-6:
                longer.append((q, c["id"]))
            if q < 1 - 1e-6:
                shorter.append((q, c["id"]))
    ratios.sort()
    longer.sort()
    shorter.sort()
    print(f"cases {n}; Ruckig solves {solved}, we fail {len(we_fail)} of them {we_fail[:5]}; "
          f"we solve {only_ours} that Ruckig fails")
    if ratios:
        m = len(ratios)
        print(f"no brake pre-phase: {m} compared, duration ratio median-1 {ratios[m // 2] - 1:.1e}, "
              f"p99-1 {ratios[int(m * 0.99)] - 1:.1e}, max {ratios[-1]:.4f}")
    print(f"longer than Ruckig by > 1e-6: {len(longer)}, worst {longer[-5:]}")
    print(f"shorter than Ruckig by > 1e-6: {len(shorter)}, {shorter[:5]}")
    print(f"our final-state errors above tolerance: {len(bad_final)} {sorted(bad_final)[-5:]}")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    g = sub.add_parser("gen")
    g.add_argument("--seed", type=int, default=23)
    g.add_argument("--count", type=int, default=100000)
    g.add_argument("--max-dofs", type=int, default=3)
    g.add_argument("--sample-dt", type=float, default=100.0)
    c = sub.add_parser("compare")
    c.add_argument("cases")
    c.add_argument("results")
    a = p.parse_args()
    gen(a) if a.cmd == "gen" else compare(a)


if __name__ == "__main__":
    sys.exit(main())
