#!/usr/bin/env python3
"""Reference optimum for the waypoint target of issue #4: how fast can *any* jerk-limited
trajectory through a polyline's corridor be, against stopping at every waypoint?

    cargo test --release -p controller --test otg_waypoints export_test_polylines \\
        -- --ignored --nocapture | grep '^{' > /tmp/polylines.jsonl
    pip install casadi          # bundles IPOPT
    python3 controller/benches/corridor_optimum.py < /tmp/polylines.jsonl

Offline analysis, not part of the controller (it allocates, takes seconds and is local, not
global). Per polyline it solves a direct transcription with IPOPT:
- one phase per segment with its own duration T_i and `--intervals` intervals of constant
  jerk per joint, integrated exactly; the objective is the sum of the T_i;
- phase i stays in segment i's *cylinder* (perpendicular weighted distance ≤ δ·margin, arc
  length within the segment), a subset of its capsule, at every knot and interval midpoint;
  consecutive phases share their boundary state, so the switch from segment i to i + 1
  happens where both cylinders hold;
- |j| ≤ jmax per interval, |a| ≤ amax at the knots (a is linear between them), |v| ≤
  (1 − 5e-4)·vmax at the knots and midpoints (v is quadratic in between: the margin covers
  its peak); rest at the first and the last waypoint.

The solution is then **verified independently**: sampled `--verify` times per interval
against the whole polyline (the capsules) and the limits. The deviation it reports adds the
Lipschitz margin (a bound of the weighted speed × half the sample step, which sets the
sample count so that the margin stays within 1 % of δ), so "verified" means the
trajectory provably stays within δ and its v and a stay within the limits up to the sampled
velocity peaks (reported as `limits`, the worst |x|/limit). A verified duration is
achievable: an upper bound of the true optimum. IPOPT finds a local optimum, so the true one
may be lower still.

Output: one line per polyline (ratio of the optimum found to stopping at every waypoint, our
generator's ratio from the export, the verified deviation / δ, the limit ratio), then the
medians. docs/otg.md has the figures.
"""
import argparse
import json
import sys

import casadi as ca
import numpy as np


def polyline_distance(wp, w, q):
    """Weighted distance of each row of q (N × D) to the polyline wp (n × D)."""
    x = q * w
    best = np.full(len(q), np.inf)
    for a, b in zip(wp[:-1] * w, wp[1:] * w):
        d = b - a
        l2 = d @ d
        t = np.zeros(len(q)) if l2 == 0 else np.clip((x - a) @ d / l2, 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(x - a - t[:, None] * d, axis=1))
    return best


def restriction(wp, w, i, no_overshoot, planar):
    """Optional constraints on phase i's knots, to measure what a shape is worth:
    - `no_overshoot`: in the corner's plane (weighted), the point may neither pass corner i
      along the previous direction after it, nor swing out against the next direction
      before corner i + 1 (the shapes our two-motion corners cannot make);
    - `planar`: the point stays in the span of the previous, own and next direction at
      corner i (no joint lags out of it).
    Returns a function of the knot position giving the constraints."""
    n = len(wp) - 1

    def unit(a):
        d = w * (wp[a + 1] - wp[a])
        return d / np.linalg.norm(d)

    def along(p, c, ea, eb, first):
        # Coordinate of w·(p − wp[c]) along ea (first) or eb in the basis (ea, eb).
        u = w * p - w * wp[c]
        g = float(ea @ eb)
        da, db = ca.dot(u, ea), ca.dot(u, eb)
        return (da - g * db) / (1 - g * g) if first else (db - g * da) / (1 - g * g)

    span = [unit(j) for j in (i - 1, i, i + 1) if 0 <= j < n]
    full, _ = np.linalg.qr(np.array(span).T, mode="complete")
    across = full[:, len(span):].T

    def turns(a, b):
        # A corner without a turn (or an exact reversal) has no plane to measure in.
        return abs(float(unit(a) @ unit(b))) < 1 - 1e-9

    def constraints(p):
        out = []
        if no_overshoot and i > 0 and turns(i - 1, i):
            out.append(along(p, i, unit(i - 1), unit(i), True) <= 0)
        if no_overshoot and i + 1 < n and turns(i, i + 1):
            out.append(along(p, i + 1, unit(i), unit(i + 1), False) >= 0)
        if planar and len(across):
            out.append(ca.mtimes(across, w * p - w * wp[i]) == 0)
        return out

    return constraints


def solve(rec, intervals, margin, samples, delta=None, no_overshoot=False, planar=False,
          reserve=0.0):
    wp = np.array(rec["wp"])
    stop = np.array(rec["stop"])
    w = np.array(rec["weights"])
    vmax, amax, jmax = (np.array(rec[k]) for k in ("vmax", "amax", "jmax"))
    # Our generator keeps this share of a and j in reserve for braking, except on line
    # pieces from rest to rest: applying it everywhere makes the optimum slightly slower.
    amax, jmax = amax * (1.0 - reserve), jmax * (1.0 - reserve)
    delta = rec["delta"] if delta is None else delta
    n, dofs, m = len(wp) - 1, wp.shape[1], intervals
    knots = n * m
    opti = ca.Opti()
    T = opti.variable(n)
    P, V, A = (opti.variable(dofs, knots + 1) for _ in range(3))
    J = opti.variable(dofs, knots)
    for X, x0, x1 in ((P, wp[0], wp[n]), (V, 0, 0), (A, 0, 0)):
        opti.subject_to(X[:, 0] == x0)
        opti.subject_to(X[:, knots] == x1)
    opti.subject_to(T >= 1e-3)
    r = delta * margin
    vcap = vmax * (1.0 - 5e-4)
    for i in range(n):
        h = T[i] / m
        a0 = w * wp[i]
        e = w * (wp[i + 1] - wp[i])
        length = np.linalg.norm(e)
        e = e / length if length > 0 else e

        def in_cylinder(p):
            u = w * p - a0
            s = ca.dot(u, e)
            opti.subject_to(ca.sumsqr(u) - s * s <= r * r)
            opti.subject_to(opti.bounded(0, s, length))

        restrict = restriction(wp, w, i, no_overshoot, planar)
        for k in range(m):
            g = i * m + k
            p, v, a, j = P[:, g], V[:, g], A[:, g], J[:, g]
            for c in restrict(P[:, g]):
                opti.subject_to(c)
            opti.subject_to(P[:, g + 1] == p + v * h + a * h**2 / 2 + j * h**3 / 6)
            opti.subject_to(V[:, g + 1] == v + a * h + j * h**2 / 2)
            opti.subject_to(A[:, g + 1] == a + j * h)
            opti.subject_to(opti.bounded(-jmax, j, jmax))
            opti.subject_to(opti.bounded(-vcap, v + a * h / 2 + j * h**2 / 8, vcap))
            in_cylinder(p)
            in_cylinder(p + v * h / 2 + a * h**2 / 8 + j * h**3 / 48)
        in_cylinder(P[:, (i + 1) * m])
    for X, lim in ((V, vcap), (A, amax)):
        box = np.tile(lim[:, None], (1, knots + 1))
        opti.subject_to(opti.bounded(-box, X, box))
    opti.minimize(ca.sum1(T))
    # Start from stopping at every waypoint (minimum-jerk shape at the stop durations).
    guess = [np.zeros((dofs, knots + 1)) for _ in range(3)]
    for i in range(n):
        d = wp[i + 1] - wp[i]
        for k in range(m + 1):
            t = k / m
            s = (10 * t**3 - 15 * t**4 + 6 * t**5, (30 * t**2 - 60 * t**3 + 30 * t**4) / stop[i],
                 (60 * t - 180 * t**2 + 120 * t**3) / stop[i] ** 2)
            for X, x in zip(guess, s):
                X[:, i * m + k] = x * d
            guess[0][:, i * m + k] += wp[i]
    for X, x in zip((P, V, A), guess):
        opti.set_initial(X, x)
    opti.set_initial(T, stop)
    opti.set_initial(J, 0)
    opti.solver("ipopt", {"print_time": 0},
                {"max_iter": 3000, "print_level": 0, "sb": "yes", "tol": 1e-7})
    try:
        sol, status = opti.solve(), "solved"
    except RuntimeError:
        sol, status = opti.debug, "not solved"
    Tv = np.atleast_1d(sol.value(T))
    Pv, Vv, Av, Jv = (np.atleast_2d(sol.value(X)) for X in (P, V, A, J))
    return status, Tv, verify(wp, w, (vmax, amax, jmax), delta, (Tv, Pv, Vv, Av, Jv), m, samples)


def verify(wp, w, limits, delta, solution, m, samples):
    """Worst deviation / δ (sampled plus the Lipschitz margin) and worst limit ratio."""
    vmax, amax, jmax = limits
    Tv, Pv, Vv, Av, Jv = solution
    worst_dev, worst_lim = 0.0, 0.0
    for i in range(len(Tv)):
        h = Tv[i] / m
        for k in range(m):
            g = i * m + k
            p0, v0, a0, j = Pv[:, g], Vv[:, g], Av[:, g], Jv[:, g]
            # A bound of the weighted speed over the interval, and enough samples for a
            # margin of at most 1 % of δ.
            speed = np.linalg.norm(w * (np.abs(v0) + np.abs(a0) * h + np.abs(j) * h**2 / 2))
            count = max(samples, int(np.ceil(speed * h / (0.02 * delta))))
            t = np.linspace(0.0, h, count + 1)
            q = p0 + np.outer(t, v0) + np.outer(t**2 / 2, a0) + np.outer(t**3 / 6, j)
            v = v0 + np.outer(t, a0) + np.outer(t**2 / 2, j)
            a = a0 + np.outer(t, j)
            dev = np.max(polyline_distance(wp, w, q)) + speed * h / count / 2
            worst_dev = max(worst_dev, dev)
            worst_lim = max(worst_lim, np.max(np.abs(v) / vmax), np.max(np.abs(a) / amax),
                            np.max(np.abs(j) / jmax))
    return worst_dev / delta, worst_lim


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--intervals", type=int, default=24, help="constant-jerk intervals per segment")
    ap.add_argument("--margin", type=float, default=0.95, help="corridor used, fraction of δ")
    ap.add_argument("--verify", type=int, default=64, help="least verification samples per interval")
    ap.add_argument("--delta", type=float, default=None, help="override the exported δ")
    ap.add_argument("--no-overshoot", action="store_true",
                    help="forbid passing a corner along the incoming direction and swinging out")
    ap.add_argument("--planar", action="store_true",
                    help="keep each phase in the span of its corner's directions (no lag out of it)")
    ap.add_argument("--reserve", type=float, default=0.0,
                    help="scale amax and jmax by 1 − this (our braking reserve is 0.05)")
    args = ap.parse_args()
    ratios, ours = [], []
    for line in sys.stdin:
        rec = json.loads(line)
        status, Tv, (dev, lim) = solve(rec, args.intervals, args.margin, args.verify, args.delta,
                                     args.no_overshoot, args.planar, args.reserve)
        base = sum(rec["stop"])
        ok = status == "solved" and dev <= 1.0 and lim <= 1.0 + 1e-6
        # The export's own duration is for its δ only.
        same = args.delta is None or args.delta == rec["delta"]
        mine = f"{rec['ours'] / base:.3f}" if same else "n/a (other δ)"
        print(f"seed {rec['seed']:3} waypoints {len(rec['wp']):3}: optimum found "
              f"{Tv.sum() / base:.3f} of stopping, ours {mine}; "
              f"deviation/δ {dev:.3f}, limits {lim:.6f}: "
              f"{'verified' if ok else status + ', NOT verified'}", flush=True)
        if ok:
            ratios.append(Tv.sum() / base)
            ours.append(rec["ours"] / base)
    if ratios:
        print(f"{len(ratios)} verified: optimum found median {np.median(ratios):.3f} "
              f"(max {np.max(ratios):.3f})", end="")
        if args.delta is None:
            print(f"; ours on the same polylines median {np.median(ours):.3f} "
                  f"(max {np.max(ours):.3f})", end="")
        print()


if __name__ == "__main__":
    main()
