"""Table of the training-step benchmark (train.jsonl): per-image cost of every variant
relative to Mono at the same size, and peak memory against the plain PyTorch peer."""
import json
import sys

rows = [json.loads(line) for line in open(sys.argv[1]) if line.strip()]
print(f"{'case':<18}{'width':>6}{'size':>10}{'img/s':>8}{'s/img':>8}{'vs mono':>9}"
      f"{'peak MiB':>10}{'above model':>12}")
ok = True
for r in rows:
    same = [m for m in rows if m["case"] == "mono" and m["width"] == r["width"] and m["height"] == r["height"]]
    torch_peer = [m for m in rows if m["case"] == "pytorch-fusenet" and m["width"] == r["width"] and m["height"] == r["height"]]
    rel = r["s_per_image"] / same[0]["s_per_image"] if same else float("nan")
    size = f"{r['image_width']}x{r['height']}"
    print(f"{r['case']:<18}{r['width']:>6.2f}{size:>10}{r['images_per_s']:>8.2f}{r['s_per_image']:>8.3f}"
          f"{rel:>8.2f}x{r['peak_rss_mib']:>10.0f}{r['peak_above_model_mib']:>12.0f}")
    if r["case"] in ("augment", "bayesian", "maxpool") and rel > 1.15:
        ok = False
        print(f"  target missed: {r['case']} costs {100 * (rel - 1):.0f}% more per image than mono (limit 15%)")
    # Peak RSS varies by about 1.5% between identical runs: compare with that margin.
    if r["case"] == "mono" and torch_peer and r["peak_above_model_mib"] > 1.02 * torch_peer[0]["peak_above_model_mib"]:
        ok = False
        print(f"  target missed: peak memory above the model {r['peak_above_model_mib']:.0f} MiB > "
              f"plain PyTorch {torch_peer[0]['peak_above_model_mib']:.0f} MiB")
print("training targets: " + ("met" if ok else "MISSED (see above)"))
