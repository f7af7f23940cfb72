#!/usr/bin/env python3
"""Compares two capgrasp-plan-replay --answers files (one JSON answer per scan, same scans).

Usage: bench/compare_answers.py BEFORE.jsonl AFTER.jsonl [--tolerance T]

Per scan: the neighbours (model, scale; residual, inlier share and alignment), the grasps
(source model, scale and grasp id in rank order; grasp pose, seat travel), the outcome and the
candidate count. Prints how many scans answer the same (every number within T, default 1e-9),
the largest differences, and for approximations the means of the neighbours' residual and
inlier share, of the grasps' cross-test closed share, and how many returned grasps (source,
grasp id) the two share. Exit 0 when every scan answers the same, 1 otherwise.
"""
import json
import sys


def load(path):
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def numbers(x, prefix=""):
    """Every number in a JSON value, keyed by its path."""
    out = {}
    if isinstance(x, dict):
        for k, v in x.items():
            out.update(numbers(v, f"{prefix}.{k}"))
    elif isinstance(x, list):
        for i, v in enumerate(x):
            out.update(numbers(v, f"{prefix}[{i}]"))
    elif isinstance(x, (bool, str)) or x is None:
        out[prefix] = x
    else:
        out[prefix] = float(x)
    return out


def grasp_key(g):
    s = g["source"]
    return (s["model_id"], s["scale"], s["grasp_id"])


def main():
    args = sys.argv[1:]
    tol = 1e-9
    if "--tolerance" in args:
        i = args.index("--tolerance")
        tol = float(args[i + 1])
        del args[i : i + 2]
    if len(args) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    before, after = load(args[0]), load(args[1])
    if len(before) != len(after):
        print(f"{len(before)} answers against {len(after)}")
        return 1
    same = 0
    worst = {}
    shared = total = 0
    stats = {"before": {"residual_m": [], "inlier_fraction": [], "closed_share": []},
             "after": {"residual_m": [], "inlier_fraction": [], "closed_share": []}}
    for s, (a, b) in enumerate(zip(before, after)):
        for name, ans in (("before", a), ("after", b)):
            for n in ans["neighbours"]:
                stats[name]["residual_m"].append(n["residual_m"])
                stats[name]["inlier_fraction"].append(n["inlier_share"])
            for g in ans["grasps"]:
                c = g["crosstest"]
                if c["tested"]:
                    stats[name]["closed_share"].append(c["closed"] / c["tested"])
        ka = [grasp_key(g) for g in a["grasps"]]
        kb = set(grasp_key(g) for g in b["grasps"])
        shared += sum(1 for k in ka if k in kb)
        total += max(len(ka), len(kb))
        na, nb = numbers(a), numbers(b)
        ok = na.keys() == nb.keys()
        for k in na.keys() & nb.keys():
            x, y = na[k], nb[k]
            if isinstance(x, float) and isinstance(y, float):
                d = abs(x - y)
                field = "".join(c for c in k if not c.isdigit())
                if d > worst.get(field, (0, None))[0]:
                    worst[field] = (d, s)
                if d > tol:
                    ok = False
            elif x != y:
                ok = False
                worst.setdefault("".join(c for c in k if not c.isdigit()), ("differs", s))
        same += ok
    print(f"{same} of {len(before)} scans answer the same (tolerance {tol})")
    print(f"returned grasps shared (source model, scale, grasp id): {shared} of {total}")
    for name in ("before", "after"):
        m = {k: (sum(v) / len(v) if v else 0) for k, v in stats[name].items()}
        print(f"{name}: mean neighbour residual {m['residual_m'] * 1000:.3f} mm, inlier share "
              f"{m['inlier_fraction']:.3f}, returned grasps' cross-test closed share "
              f"{m['closed_share']:.3f}")
    diffs = sorted(((v[0], k, v[1]) for k, v in worst.items() if v[0] != 0),
                   key=lambda t: -t[0] if isinstance(t[0], float) else float("-inf"))
    for d, k, s in diffs[:8]:
        print(f"  largest difference {d} at {k} (scan {s})")
    return 0 if same == len(before) else 1


if __name__ == "__main__":
    sys.exit(main())
