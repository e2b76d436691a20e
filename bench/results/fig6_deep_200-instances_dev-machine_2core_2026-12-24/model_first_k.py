#!/usr/bin/env python3
# A seeder computed from the recorded runs, not run: the model's seeds for the first k trials, then
# Rand Data's (or Rand's) seeds. Exact for these seeds: every trial is an independent projection with
# Ipopt's deterministic settings (no wall-clock budget), so "model first k, then B" solves an instance
# at trial a <= k if the model's run did, else at k + b if B's run solved it at its trial b <= 10 - k
# (its first 10 - k seeds), else not (10). Repeat 0 of each report.
import json, os
here = os.path.dirname(os.path.abspath(__file__))
ho = os.path.join(here, "..", "trials_handover_hard_200-instances_pool592_retuned_dev-machine_2core_2026-12-24")
runs = {"assembly": ("trials_assembly_deep.json", os.path.join(here, "trials_assembly_rand-data.json"), os.path.join(here, "trials_assembly_rand.json")),
        "handover": ("trials_handover_deep.json", os.path.join(ho, "trials_handover_rand-data.json"), os.path.join(ho, "trials_handover_rand.json"))}
first = lambda p: [v[0] for v in json.load(open(p))["per_instance_first_trial"]]
mean = lambda xs: sum(x if x > 0 else 10 for x in xs) / len(xs)
for task, (d, rd, rn) in runs.items():
    D, RD, RN = first(os.path.join(here, d)), first(rd), first(rn)
    print(f"{task}: model alone {mean(D):.2f}, Rand Data {mean(RD):.2f}, Rand {mean(RN):.2f}")
    for k in range(1, 5):
        for name, B in (("Rand Data", RD), ("Rand", RN)):
            out = [a if 0 < a <= k else (k + b if 0 < b <= 10 - k else 0) for a, b in zip(D, B)]
            print(f"  model first {k}, then {name}: {mean(out):.2f} trials, solved {100 * sum(x > 0 for x in out) / len(out):.1f} %")
