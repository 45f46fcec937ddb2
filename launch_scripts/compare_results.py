#!/usr/bin/env python3
"""Compares two gimbal_experiment JSON files entry by entry (IAE, ISE,
final f and sigma) and exits non-zero if any relative difference exceeds
--rtol (default 1e-9)."""
import argparse, json, sys

def flat(doc):
    out = {}
    for run in doc["runs"]:
        for axis, e in run["experiments"].items():
            key = (run["controller"], axis)
            out[key + ("tracking", "iae")] = e["tracking"]["iae"]
            out[key + ("tracking", "ise")] = e["tracking"]["ise"]
            for other, m in e["coupling"].items():
                out[key + (other, "iae")] = m["iae"]
                out[key + (other, "ise")] = m["ise"]
            for i, v in enumerate(e.get("final_f", [])):
                out[key + ("final_f", i)] = v
            for i, v in enumerate(e.get("final_sigma", [])):
                out[key + ("final_sigma", i)] = v
    return out

ap = argparse.ArgumentParser()
ap.add_argument("a"); ap.add_argument("b"); ap.add_argument("--rtol", type=float, default=1e-9)
args = ap.parse_args()
a, b = flat(json.load(open(args.a))), flat(json.load(open(args.b)))
if a.keys() != b.keys():
    print("different entries:", sorted(set(a) ^ set(b)), file=sys.stderr); sys.exit(1)
worst, worst_key = 0.0, None
for k in a:
    x, y = a[k], b[k]
    d = abs(x - y) / max(abs(x), abs(y), 1e-300)
    if d > worst: worst, worst_key = d, k
metrics = [k for k in a if k[3] in ("iae", "ise")]
print(f"{len(metrics)} IAE/ISE values and {len(a) - len(metrics)} final gains compared; "
      f"largest relative difference {worst:.3e}" + (f" at {worst_key}" if worst_key else ""))
sys.exit(0 if worst <= args.rtol else 1)
