"""Table of the fusion benchmark (fuse.jsonl): keyframes/s of mvcnet-fuse at each graph
and allocator setting against the plain PyTorch peer (tests/bench/fusion_pytorch.py).
"plain, default" is mvcnet-fuse before issue 15, "frozen, reuse" as users run it now.
Targets: as users run it >= 2.5x before, and >= 2x plain PyTorch eager (its default)."""
import json
import sys

rows = [json.loads(line) for line in open(sys.argv[1]) if line.strip()]


def label(r):
    if r["case"] == "pytorch-fusion":
        mode = {"eager": "eager", "frozen": "frozen channels_last", "onednn": "optimize_for_inference"}
        return f"plain PyTorch, {mode[r['mode']]}, {r['alloc']} alloc"
    return f"mvcnet-fuse, {r['graph']}, {r['alloc']} alloc"


print(f"{'case':<44}{'width':>6}{'keyframes/s':>12}{'vs before':>10}{'vs PyTorch eager':>17}"
      f"{'network s':>10}{'sys s':>7}")
ok = True
for r in rows:
    same = [m for m in rows if m["width"] == r["width"]]
    before = next((m for m in same if m.get("graph") == "plain" and m.get("alloc") == "default"), None)
    eager = next((m for m in same if m.get("mode") == "eager"), None)
    vs_before = r["keyframes_per_s"] / before["keyframes_per_s"] if before else float("nan")
    vs_eager = r["keyframes_per_s"] / eager["keyframes_per_s"] if eager else float("nan")
    sys_s = r.get("system_s", r.get("system_s_total", float("nan")))
    print(f"{label(r):<44}{r['width']:>6.2f}{r['keyframes_per_s']:>12.4f}{vs_before:>9.2f}x"
          f"{vs_eager:>16.2f}x{r['network_s']:>10.2f}{sys_s:>7.1f}")
    if r.get("graph") == "frozen" and r.get("alloc") == "reuse":
        if vs_before < 2.5:
            ok = False
            print(f"  target missed: {vs_before:.2f}x mvcnet-fuse before (target 2.5x)")
        if vs_eager < 2.0:
            ok = False
            print(f"  target missed: {vs_eager:.2f}x plain PyTorch eager (target 2x)")
print("fusion targets: " + ("met" if ok else "MISSED (see above)"))
