"""Table of the training-step benchmark (train.jsonl). Each row is a case at a setting
(memory format, allocator): "contiguous, reuse" is mvcnet-train as users run it (its
defaults), "contiguous, default" the step before issue 15 and a PyTorch user's default,
"channels_last, reuse" the train.memory_format option. Checks the
targets: Mono and MaxPool as users run them >= 1.2x the plain PyTorch FuseNet-SF3 at its
default (full width, 320x240); each multi-view variant <= 15% more per image than Mono at
the same setting; peak memory above the model within 2% of the peer's at the same setting."""
import json
import sys

rows = [json.loads(line) for line in open(sys.argv[1]) if line.strip()]


def setting(r):
    return f"{r.get('memory_format', 'contiguous')}, {r.get('alloc', 'default')}"


def find(case, r, fmt=None, alloc=None):
    for m in rows:
        if (m["case"] == case and m["width"] == r["width"] and m["height"] == r["height"]
                and m.get("memory_format", "contiguous") == (fmt or r.get("memory_format", "contiguous"))
                and m.get("alloc", "default") == (alloc or r.get("alloc", "default"))):
            return m
    return None


print(f"{'case':<16}{'setting':<26}{'width':>6}{'size':>9}{'s/img':>8}{'vs mono':>9}"
      f"{'vs peer':>9}{'sys s/step':>11}{'above model MiB':>16}")
ok = True
for r in rows:
    mono = find("mono", r)
    peer = find("pytorch-fusenet", r, "contiguous", "default")
    rel = r["s_per_image"] / mono["s_per_image"] if mono else float("nan")
    speedup = peer["s_per_image"] / r["s_per_image"] if peer else float("nan")
    size = f"{r['image_width']}x{r['height']}"
    print(f"{r['case']:<16}{setting(r):<26}{r['width']:>6.2f}{size:>9}{r['s_per_image']:>8.3f}"
          f"{rel:>8.2f}x{speedup:>8.2f}x{r.get('system_s_per_step', float('nan')):>11.2f}"
          f"{r['peak_above_model_mib']:>16.0f}")
    users = setting(r) == "contiguous, reuse"
    if users and r["case"] in ("augment", "bayesian", "maxpool") and rel > 1.15:
        ok = False
        print(f"  target missed: {r['case']} costs {100 * (rel - 1):.0f}% more per image than mono (limit 15%)")
    if users and r["case"] in ("mono", "maxpool") and r["width"] == 1.0 and speedup < 1.2:
        ok = False
        print(f"  target missed: {r['case']} {speedup:.2f}x plain PyTorch's default (target 1.2x)")
    same_peer = find("pytorch-fusenet", r)
    if (r["case"] == "mono" and same_peer
            and r["peak_above_model_mib"] > 1.02 * same_peer["peak_above_model_mib"]):
        ok = False
        print(f"  target missed: peak memory above the model {r['peak_above_model_mib']:.0f} MiB > "
              f"plain PyTorch {same_peer['peak_above_model_mib']:.0f} MiB at the same setting")
print("training targets: " + ("met" if ok else "MISSED (see above)"))
