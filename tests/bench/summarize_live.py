#!/usr/bin/env python3
"""mvcnet-live's benchmark table (scripts/bench_live.sh): reads BUILD/bench/live/ and
writes live.json and live.md beside it, and prints the tables."""
import json
import os
import sys

out = sys.argv[1]
rows, quality = [], []


def load(path):
    with open(path) as f:
        return json.load(f)


def lat(s, key, field):
    return s["latency_ms"][key][field]


for name in sorted(os.listdir(out)):
    base = os.path.join(out, name)
    if not os.path.isdir(os.path.join(base, "offline")):
        continue
    times = load(os.path.join(base, "offline", "times.json"))
    offline_s = times["track_s"] + times["fuse_s"] + times["map_s"]
    stream_s = None
    for case in sorted(os.listdir(base)):
        summary = os.path.join(base, case, "scene", "summary.json")
        if not os.path.isfile(summary):
            continue
        s = load(summary)
        stream_s = s["stream_seconds"]
        frames = s["frames_tracked"]
        rows.append({
            "stream": name, "case": case,
            "camera": "x".join(map(str, s["camera_resolution"])),
            "model": "x".join(map(str, s["model_resolution"])),
            "frames": frames, "stream_s": stream_s, "wall_s": s["wall_seconds"],
            "real_time_factor": s["real_time_factor"],
            "segmented_share": s["frames_segmented"] / frames,
            "skipped_for_labels": s["frames_skipped_for_labels"],
            "keyframes": s["keyframes"], "keyframes_labelled": s["keyframes_labelled"],
            "depth_in_map_p95_ms": lat(s, "arrival_to_depth_in_map", "p95_ms"),
            "depth_in_map_max_ms": lat(s, "arrival_to_depth_in_map", "max_ms"),
            "labels_in_map_p95_ms": lat(s, "arrival_to_labels_in_map", "p95_ms"),
            "tracked_p95_ms": lat(s, "arrival_to_tracked", "p95_ms"),
            "track_p50_ms": lat(s, "track", "p50_ms"),
            "segment_p50_ms": lat(s, "segment", "p50_ms"),
            "align_p50_ms": lat(s, "align", "p50_ms"),
            "fuse_p50_ms": lat(s, "fuse", "p50_ms"),
            "integrate_depth_p50_ms": lat(s, "integrate_depth", "p50_ms"),
            "integrate_labels_p50_ms": lat(s, "integrate_labels", "p50_ms"),
            "queue_peaks": s["queue_peaks"],
        })
        ev = os.path.join(base, case, "eval", "summary.json")
        # The 320x240 network is untrained (timing only): its maps are not scored.
        if os.path.isfile(ev) and name != "synth320":
            quality.append((name, "mvcnet-live " + case, load(ev)))
    if stream_s:
        rows.append({"stream": name, "case": "offline: track + fuse + map",
                     "frames": None, "stream_s": stream_s, "wall_s": offline_s,
                     "real_time_factor": stream_s / offline_s, "offline_times_s": times})
    ev = os.path.join(base, "offline", "map", "summary.json")
    if os.path.isfile(ev) and "evaluation" in load(ev) and name != "synth320":
        quality.append((name, "offline tools", load(ev)))


def fmt(v, spec=".2f"):
    return "-" if v is None else format(v, spec)


lines = ["| stream | run | frames | real-time factor | segmented | keyframes labelled | "
         "depth in map p95 / max (ms) | labels in map p95 (ms) | track / segment / fuse / "
         "integrate p50 (ms) |", "|" + "---|" * 9]
for r in rows:
    if r["frames"] is None:
        t = r["offline_times_s"]
        lines.append(f"| {r['stream']} | {r['case']} ({t['track_s']:.1f} + {t['fuse_s']:.1f} + "
                     f"{t['map_s']:.1f} s) | | {r['real_time_factor']:.2f} | all | all | | | |")
        continue
    lines.append(
        f"| {r['stream']} ({r['camera']}, model {r['model']}) | {r['case']} | {r['frames']} | "
        f"{r['real_time_factor']:.2f} | {100 * r['segmented_share']:.0f} % | "
        f"{r['keyframes_labelled']} of {r['keyframes']} | {r['depth_in_map_p95_ms']:.1f} / "
        f"{r['depth_in_map_max_ms']:.1f} | {r['labels_in_map_p95_ms']:.0f} | "
        f"{r['track_p50_ms']:.1f} / {r['segment_p50_ms']:.1f} / {r['fuse_p50_ms']:.2f} / "
        f"{r['integrate_depth_p50_ms']:.1f} |")
qlines = ["| stream | map | 3D label acc. (views) | 3D mIoU (views) | surface label acc. | "
          "surface mIoU | distance mean (mm) | completeness |", "|" + "---|" * 8]
qjson = []
for name, which, s in quality:
    e = s.get("evaluation", {})
    v = e.get("against_views", {}).get("scores", {})
    sf = e.get("against_surface", {})
    sf = sf if isinstance(sf, dict) else {}
    lab = sf.get("labels", {})
    q = {"stream": name, "map": which, "view_accuracy": v.get("pixel_accuracy"),
         "view_miou": v.get("mean_iou"), "surface_accuracy": lab.get("pixel_accuracy"),
         "surface_miou": lab.get("mean_iou"), "mean_distance_m": sf.get("mean_distance_m"),
         "completeness": sf.get("completeness")}
    qjson.append(q)
    pct = lambda x: "-" if x is None else f"{100 * x:.2f} %"
    qlines.append(f"| {name} | {which} | {pct(q['view_accuracy'])} | {pct(q['view_miou'])} | "
                  f"{pct(q['surface_accuracy'])} | {pct(q['surface_miou'])} | "
                  f"{fmt(None if q['mean_distance_m'] is None else 1e3 * q['mean_distance_m'], '.1f')} | "
                  f"{pct(q['completeness'])} |")
text = "\n".join(lines) + "\n\n" + "\n".join(qlines) + "\n"
print(text)
with open(os.path.join(out, "live.md"), "w") as f:
    f.write(text)
with open(os.path.join(out, "live.json"), "w") as f:
    json.dump({"runs": rows, "quality": qjson}, f, indent=2)
