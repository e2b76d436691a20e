#!/usr/bin/env python3
"""Which early-stop rule for Ipopt (ProjectionOptions::stall_*), chosen offline from recorded runs.

    bench_pool_waste --configs base --scenes 10 --traces T.json --json B.json
    bench/pool_stall_rules.py T.json OUT.json

A run cut off by a rule is exactly the recorded run up to the stop (Ipopt is deterministic: the
real run of bench_pool_waste's `stall` configuration matched this simulation solve for solve), so
per rule: lost = feasible solves it stops before their last iteration, saved = the iterations
(and their share of each solve's wall time) after the stop. Rules are chosen on scenes 1-5
("train") and checked on scenes 6-10 ("test").
  rel K F FLOOR: the projector's rule (projector.h): stop at k >= K when best(k) > F * best(k - K)
                 and inf_pr(k) > FLOOR, best = the running minimum of inf_pr;
  abs A B:       stop at k >= A when best(k) > B.
"""
import json
import math
import sys


def running_min(tr):
    out, m = [], math.inf
    for v in tr:
        if math.isfinite(v):
            m = min(m, v)
        out.append(m)
    return out


def rel_rule(K, f, fl):
    def stop(t):
        b, tr = t["best"], t["inf_pr"]
        for k in range(K, len(tr)):
            if b[k] > f * b[k - K] and not tr[k] <= fl:
                return k
        return -1
    return stop


def abs_rule(A, B):
    def stop(t):
        b = t["best"]
        for k in range(A, len(b)):
            if b[k] > B:
                return k
        return -1
    return stop


def evaluate(stop, solves):
    lost = stopped = 0
    saved = total = ms_saved = ms_total = 0.0
    for t in solves:
        k, n = stop(t), len(t["inf_pr"]) - 1
        total += n + 1
        ms_total += t["wall_ms"]
        if k < 0 or k >= n:
            continue
        stopped += 1
        lost += t["feasible"]
        saved += n - k
        ms_saved += t["wall_ms"] * (n - k) / (n + 1)
    return {"lost": lost, "stopped": stopped, "feasible": sum(t["feasible"] for t in solves), "solves": len(solves),
            "iterations_saved": saved / total if total else 0, "time_saved": ms_saved / ms_total if ms_total else 0}


def main():
    traces = json.load(open(sys.argv[1]))
    for t in traces:
        t["best"] = running_min(t["inf_pr"])
    rules = [(("abs", A, B), abs_rule(A, B)) for A in [20, 30, 40, 50, 60, 80, 100]
             for B in [1, 0.3, 0.1, 0.03, 0.01, 3e-3, 1e-3]]
    rules += [(("rel", K, f, fl), rel_rule(K, f, fl)) for K in [10, 20, 30, 40, 60, 80] for f in [0.99, 0.9, 0.5]
              for fl in [1e-3, 1e-2, 1e-1]]
    train = [t for t in traces if t["scene"] <= 5]
    test = [t for t in traces if t["scene"] > 5]
    out = []
    for name, r in rules:
        row = {"rule": list(name), "train": evaluate(r, train), "test": evaluate(r, test), "per_task": {}}
        for task in sorted({t["task"] for t in traces}):
            for preset in sorted({t["preset"] for t in traces}):
                row["per_task"][task + " " + preset] = evaluate(r, [t for t in traces if t["task"] == task and t["preset"] == preset])
        out.append(row)
    out.sort(key=lambda x: (x["train"]["lost"], -x["train"]["time_saved"]))
    json.dump(out, open(sys.argv[2], "w"), indent=1)
    for row in out[:15]:
        print(row["rule"], "train", row["train"], "test", row["test"])


if __name__ == "__main__":
    main()
