"""Table of scripts/bench_dist.sh: per case, images/s of 1 process x 2 threads and of
2 processes x 1 thread (the intervals after the first, which holds the warm-up), the
range over repetitions, and the share of the 2-process steps spent in the all-reduce."""
import glob, json, os, re, subprocess, sys, datetime

work, out = sys.argv[1], sys.argv[2]
cases = {}
for metrics in sorted(glob.glob(os.path.join(work, "*_p*_r*", "metrics.jsonl"))):
    run = os.path.basename(os.path.dirname(metrics))
    name, procs, rep = re.match(r"(.*)_p(\d)_r(\d+)$", run).groups()
    lines = [json.loads(l) for l in open(metrics) if '"images_per_s"' in l]
    steady = lines[1:] or lines
    ips = sum(l["images_per_s"] for l in steady) / len(steady)
    share = sum(l["allreduce_share"] for l in steady) / len(steady)
    c = cases.setdefault(name, {"1x2": [], "2x1": [], "allreduce_share": [], "bytes": 0})
    c["1x2" if procs == "1" else "2x1"].append(ips)
    if procs == "2":
        c["allreduce_share"].append(share)
        c["bytes"] = steady[-1]["allreduce_bytes_per_step"]
commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
report = {"date": datetime.date.today().isoformat(), "commit": commit, "cases": cases}
rng = lambda v: f"{min(v):.2f}-{max(v):.2f}" if v else "-"
print(f"{'case':<16} {'1 proc x 2 thr img/s':>22} {'2 proc x 1 thr img/s':>22} {'ratio':>12} {'all-reduce share':>18} {'MB/step':>8}")
for name, c in cases.items():
    ratio = [b / a for a in c["1x2"] for b in c["2x1"]]
    print(f"{name:<16} {rng(c['1x2']):>22} {rng(c['2x1']):>22} {rng(ratio):>12} "
          f"{rng([100 * s for s in c['allreduce_share']]) + ' %':>18} {c['bytes'] / 1e6:>8.1f}")
json.dump(report, open(out, "w"), indent=2)
print(f"(commit {commit}, {report['date']}; {out})")
