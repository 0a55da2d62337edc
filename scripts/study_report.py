#!/usr/bin/env python3
"""Results tables and the paper's four claims, with 95% intervals, from a finished study.

    python3 scripts/study_report.py --manifest MANIFEST.json --out DIR
        [--bootstrap 2000] [--seed 0] [--commit SHA] [--date YYYY-MM-DD]

Writes DIR/results.json, DIR/claims.json and DIR/results.md, each atomically (a temporary
file in DIR, then os.replace), and only once every input has been read and checked. Bad
input: a message naming the file and the key on stderr, exit status 2, nothing written.

Inputs
------
The manifest lists the runs: {"protocol", "world", "runs": [{"model", "seed", "group"
(main | start | ablation), "ablation" ("" unless the group is ablation), "world",
"train_summary", "report", "confusions"}]}; relative paths are relative to the manifest's
folder. Per run: the training summary (iterations, labelled_keyframe_presentations,
stop_reason, best_iteration, training_seconds), the evaluator's report (scores per set
"single" and "fused") and the per-keyframe confusion matrices of both sets.

Scores
------
A confusion matrix c has K rows (true class 1..K) and K + 1 columns (column 0: no
predicted label, column j: predicted class j); void ground truth is not counted. As in
mvcnet/eval/confusion_matrix.cpp: pixel accuracy = sum_i c[i][i+1] / sum c; class
accuracy = mean over classes with pixels of c[i][i+1] / row_i; IoU_i = c[i][i+1] / (row_i
+ col_i - c[i][i+1]) with col_i summed over the rows of column i+1, defined where that
denominator is > 0; mIoU = mean of the defined IoUs (0 if none). mIoU is not a sum over
keyframes, so a set's mIoU is that of the matrix summed over its keyframes; the script
checks that this equals the report's mean_iou (within 1e-6).

Statistics
----------
A model's score is the mean over its seeds (runs) of each run's mIoU. Each claim is a
difference of such scores, in percentage points. Its 95% interval is a percentile
bootstrap with two levels of resampling, B replicates drawn from random.Random(--seed):
  1. the test keyframes, drawn with replacement once per replicate and shared by every
     run and model (the comparison is paired: all models are scored on the same draw);
  2. each model's seeds, drawn with replacement independently per model (one draw per
     model and replicate, shared by its single-view and fused scores).
In a replicate a run's mIoU is that of its confusion matrices summed over the drawn
keyframes (with their multiplicities), a model's score is the mean over its drawn seeds,
and the claim's difference is computed from those scores (for "best of several", the max
is taken inside the replicate). The interval is the 2.5th and 97.5th percentile of the B
differences (linear interpolation between order statistics). Verdict: "reproduced" when
the interval lies above 0, "contradicted" when below, else "inconclusive". With one seed
per model the seed level is trivial and the interval covers test keyframe variation only.
An ablation is compared with the main run of the same model and seed, with a paired
keyframe-only bootstrap of the difference in single-view mIoU (the same keyframe draws).

Summing the matrices only needs, per class, the diagonal, the row sum and the column sum,
so each keyframe is reduced to 3K integers once and a replicate sums those.
"""
import argparse
import hashlib
import json
import math
import os
import random
import re
import shlex
import statistics
import sys
import tempfile

SETS = ("single", "fused")
SCORES = ("pixel_accuracy", "class_accuracy", "mean_iou", "consistency")
GROUPS = ("start", "main", "ablation")
START, FUSENET, MONO = "starting network", "FuseNet-SF3", "MVCNet-Mono"
AUGMENT, BAYESIAN, MAXPOOL = "MVCNet-Augment", "MVCNet-Bayesian", "MVCNet-MaxPool"
MODEL_ORDER = (START, FUSENET, MONO, AUGMENT, BAYESIAN, MAXPOOL)
MULTI_VIEW = (AUGMENT, BAYESIAN, MAXPOOL)
MIOU_TOLERANCE = 1e-6
RUN_KEYS = ("model", "seed", "group", "ablation", "world", "train_summary", "report",
            "confusions")
PATH_KEYS = ("train_summary", "report", "confusions")


class StudyError(Exception):
    """Bad input: the message names the file and the key."""


# ---------------------------------------------------------------------------- checks

def is_int(v):
    return isinstance(v, int) and not isinstance(v, bool)


def is_number(v):
    return (isinstance(v, (int, float)) and not isinstance(v, bool)
            and math.isfinite(v))


def is_fraction(v):
    return is_number(v) and 0 <= v <= 1


def is_str(v):
    return isinstance(v, str)


def is_object(v):
    return isinstance(v, dict)


def is_str_list(v):
    return isinstance(v, list) and bool(v) and all(isinstance(x, str) for x in v)


KINDS = {is_int: "an integer", is_number: "a number", is_fraction: "a number in [0, 1]",
         is_str: "a string", is_object: "an object", is_str_list: "a non-empty list of strings"}


def require(obj, key, check, path, where=""):
    """obj[key], which must pass check; else a StudyError naming path and key."""
    name = where + key
    if not isinstance(obj, dict) or key not in obj:
        raise StudyError(f"{path}: key '{name}' missing")
    value = obj[key]
    if not check(value):
        raise StudyError(f"{path}: key '{name}' must be {KINDS[check]}, got {value!r:.60}")
    return value


def load_json(path, what):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except FileNotFoundError:
        raise StudyError(f"{path}: {what} not found") from None
    except OSError as e:
        raise StudyError(f"{path}: cannot read the {what} ({e.strerror})") from None
    except ValueError as e:
        raise StudyError(f"{path}: the {what} is not valid JSON ({e})") from None


def load_object(path, what):
    obj = load_json(path, what)
    if not isinstance(obj, dict):
        raise StudyError(f"{path}: the {what} must be a JSON object")
    return obj


# ---------------------------------------------------------------------------- scores

def scores(counts, classes):
    """Pixel accuracy, class accuracy and mIoU of a row-major K x (K+1) confusion matrix,
    exactly as mvcnet/eval/confusion_matrix.cpp computes them."""
    K = classes
    stats = keyframe_stats(counts, K)
    diag, row = stats[:K], stats[K:2 * K]
    pixels = sum(row)
    acc = [diag[i] / row[i] for i in range(K) if row[i] > 0]
    return {"pixel_accuracy": sum(diag) / pixels if pixels else 0.0,
            "class_accuracy": sum(acc) / len(acc) if acc else 0.0,
            "mean_iou": mean_iou_of_stats(stats, K)}


def keyframe_stats(counts, classes):
    """The 3K integers mIoU needs: per class the diagonal, row sum and column sum
    (columns 1..K); all three are linear in the matrix, so they sum over keyframes."""
    K = classes
    diag, row, col = [0] * K, [0] * K, [0] * K
    for i in range(K):
        r = counts[i * (K + 1):(i + 1) * (K + 1)]
        row[i], diag[i] = sum(r), r[i + 1]
        for j in range(K):
            col[j] += r[j + 1]
    return tuple(diag + row + col)


def mean_iou_of_stats(stats, classes):
    K = classes
    total, n = 0.0, 0
    for i in range(K):
        d = stats[i]
        union = stats[K + i] + stats[2 * K + i] - d
        if union > 0:
            total += d / union
            n += 1
    return total / n if n else 0.0


def summed_stats(per_keyframe, draw):
    """The stats summed over the keyframes at the indices in draw (repeats count)."""
    return list(map(sum, zip(*[per_keyframe[k] for k in draw])))


def mean(values):
    return math.fsum(values) / len(values)


def percentile(sorted_values, p):
    """p-quantile (0..1) with linear interpolation between order statistics."""
    h = (len(sorted_values) - 1) * p
    lo = math.floor(h)
    hi = min(lo + 1, len(sorted_values) - 1)
    return sorted_values[lo] + (h - lo) * (sorted_values[hi] - sorted_values[lo])


# ---------------------------------------------------------------------------- inputs

def run_label(run):
    return f"run (model {run['model']!r}, seed {run['seed']}, ablation {run['ablation']!r})"


def read_manifest(path):
    manifest = load_object(path, "manifest")
    if "protocol" not in manifest:
        raise StudyError(f"{path}: key 'protocol' missing")
    world = require(manifest, "world", is_str, path)
    entries = manifest.get("runs")
    if not isinstance(entries, list) or not entries:
        raise StudyError(f"{path}: key 'runs' must be a non-empty list")
    base = os.path.dirname(os.path.abspath(path))
    runs, seen = [], set()
    for n, entry in enumerate(entries):
        run = read_run_entry(entry, path, f"runs[{n}].", base)
        if run["group"] in ("main", "start") and run["world"] != world:
            raise StudyError(f"{path}: runs[{n}].world is {run['world']!r}, but main and start "
                             f"runs must be in the manifest's world {world!r} ({run_label(run)})")
        key = (run["group"], run["model"], run["ablation"], run["world"], run["seed"])
        if key in seen:
            raise StudyError(f"{path}: runs[{n}] repeats {run_label(run)} of group "
                             f"{run['group']!r}, world {run['world']!r}")
        seen.add(key)
        runs.append(run)
    return manifest["protocol"], world, runs


def read_run_entry(entry, path, where, base):
    if not isinstance(entry, dict):
        raise StudyError(f"{path}: {where[:-1]} must be an object")
    run = {"model": require(entry, "model", is_str, path, where),
           "seed": require(entry, "seed", is_int, path, where),
           "group": require(entry, "group", is_str, path, where),
           "ablation": require(entry, "ablation", is_str, path, where),
           "world": require(entry, "world", is_str, path, where)}
    if run["group"] not in GROUPS:
        raise StudyError(f"{path}: key '{where}group' must be one of {', '.join(GROUPS)}, "
                         f"got {run['group']!r}")
    if (run["group"] == "ablation") != (run["ablation"] != ""):
        raise StudyError(f"{path}: key '{where}ablation' must be non-empty exactly when the "
                         f"group is 'ablation' ({run_label(run)}, group {run['group']!r})")
    run["paths"] = {}
    for key in PATH_KEYS:
        value = entry.get(key)
        if not isinstance(value, str) or not value:
            raise StudyError(f"{path}: key '{where}{key}' missing or not a path "
                             f"({run_label(run)})")
        full = value if os.path.isabs(value) else os.path.join(base, value)
        if not os.path.isfile(full):
            raise StudyError(f"{path}: key '{where}{key}' of {run_label(run)}: file {full} "
                             f"not found")
        run["paths"][key] = full
    run["given_paths"] = {key: entry[key] for key in PATH_KEYS}
    return run


def read_train_summary(path):
    s = load_object(path, "training summary")
    return {"iterations": require(s, "iterations", is_int, path),
            "labelled_keyframe_presentations":
                require(s, "labelled_keyframe_presentations", is_int, path),
            "stop_reason": require(s, "stop_reason", is_str, path),
            "best_iteration": require(s, "best_iteration", is_int, path),
            "training_seconds": require(s, "training_seconds", is_number, path)}


def read_report(path):
    r = load_object(path, "report")
    classes = require(r, "classes", is_str_list, path)
    sets = require(r, "sets", is_object, path)
    out = {}
    for name in SETS:
        s = require(sets, name, is_object, path, "sets.")
        where = f"sets.{name}."
        out[name] = {key: require(s, key, is_fraction, path, where) for key in SCORES[:3]}
        c = s.get("consistency")
        if c is not None and not is_fraction(c):
            raise StudyError(f"{path}: key '{where}consistency' must be a number in [0, 1]")
        out[name]["consistency"] = c
        pixels = s.get("pixels")
        out[name]["pixels"] = pixels if is_int(pixels) else None
    return classes, out


def read_confusions(path):
    c = load_object(path, "confusions")
    classes = require(c, "classes", is_str_list, path)
    sets = require(c, "sets", is_object, path)
    K, size = len(classes), len(classes) * (len(classes) + 1)
    matrices = {}
    for name in SETS:
        per_keyframe = require(sets, name, is_object, path, "sets.")
        if not per_keyframe:
            raise StudyError(f"{path}: key 'sets.{name}' has no keyframes")
        for keyframe, m in per_keyframe.items():
            if (not isinstance(m, list) or len(m) != size
                    or not all(is_int(v) and v >= 0 for v in m)):
                raise StudyError(f"{path}: key 'sets.{name}.{keyframe}' must be a list of "
                                 f"{size} non-negative integers ({K} classes x {K + 1})")
        matrices[name] = per_keyframe
    if sorted(matrices["single"]) != sorted(matrices["fused"]):
        raise StudyError(f"{path}: keys 'sets.single' and 'sets.fused' name different "
                         f"keyframes")
    return classes, matrices


def load_run(run):
    """Reads a run's three files and checks the report against the confusions."""
    paths = run["paths"]
    run["summary"] = read_train_summary(paths["train_summary"])
    report_classes, run["scores"] = read_report(paths["report"])
    classes, matrices = read_confusions(paths["confusions"])
    if report_classes != classes:
        raise StudyError(f"{paths['report']} and {paths['confusions']}: key 'classes' "
                         f"differs ({run_label(run)})")
    K = len(classes)
    run["classes"] = classes
    run["keyframes"] = sorted(matrices["single"])
    run["stats"], run["miou"] = {}, {}
    for name in SETS:
        stats = [keyframe_stats(matrices[name][k], K) for k in run["keyframes"]]
        total = summed_stats(stats, range(len(stats)))
        miou = mean_iou_of_stats(total, K)
        reported = run["scores"][name]["mean_iou"]
        if abs(miou - reported) > MIOU_TOLERANCE:
            raise StudyError(
                f"{paths['report']}: key 'sets.{name}.mean_iou' is {reported:.8f}, but the "
                f"confusions in {paths['confusions']} give {miou:.8f} ({run_label(run)}): "
                f"the files are from different evaluations")
        pixels = run["scores"][name]["pixels"]
        if pixels is not None and pixels != sum(total[K:2 * K]):
            raise StudyError(
                f"{paths['report']}: key 'sets.{name}.pixels' is {pixels}, but the confusions "
                f"in {paths['confusions']} count {sum(total[K:2 * K])} ({run_label(run)})")
        run["stats"][name], run["miou"][name] = stats, miou


def check_same_test_set(runs, manifest_path):
    """Every run must be scored on the same classes and keyframes (else the comparison,
    paired over keyframes, is meaningless)."""
    ref = runs[0]
    for run in runs[1:]:
        for what, key in (("classes", "classes"), ("keyframes", "sets")):
            if run[what] != ref[what]:
                raise StudyError(
                    f"{run['paths']['confusions']}: key '{key}' of {run_label(run)} names other "
                    f"{what} than {ref['paths']['confusions']} ({run_label(ref)}); every run "
                    f"of {manifest_path} must be evaluated on the same keyframes and classes")


# ---------------------------------------------------------------------------- claims

def diff_spec(cid, claim, a, b, set_name, group_b="main"):
    ka, kb = ("main", a), (group_b, b)
    return {"id": cid, "claim": claim,
            "definition": f"{a} {set_name} mIoU - {b} {set_name} mIoU",
            "needs": [ka, kb], "sets": [set_name],
            "fn": lambda m: m[ka, set_name] - m[kb, set_name]}


def claim_specs():
    mp, mono, aug, bay = ("main", MAXPOOL), ("main", MONO), ("main", AUGMENT), ("main", BAYESIAN)
    return [
        diff_spec(1, "multi-view training improves single-view segmentation",
                  MAXPOOL, MONO, "single"),
        {"id": 2, "claim": "MaxPool is the best multi-view variant",
         "definition": f"{MAXPOOL} single mIoU - max({AUGMENT} single mIoU, "
                       f"{BAYESIAN} single mIoU), the max taken inside each replicate",
         "needs": [mp, aug, bay], "sets": ["single"],
         "fn": lambda m: m[mp, "single"] - max(m[aug, "single"], m[bay, "single"])},
        diff_spec(3, "multi-view training improves fused segmentation",
                  MAXPOOL, MONO, "fused"),
        {"id": 4, "claim": "fusion gains more after multi-view training",
         "definition": f"({MAXPOOL} fused mIoU - {MAXPOOL} single mIoU) - "
                       f"({MONO} fused mIoU - {MONO} single mIoU)",
         "needs": [mp, mono], "sets": ["single", "fused"],
         "fn": lambda m: ((m[mp, "fused"] - m[mp, "single"])
                          - (m[mono, "fused"] - m[mono, "single"]))},
    ]


def secondary_specs(entities):
    specs = [diff_spec("S1", f"{MAXPOOL} vs {FUSENET}, single view", MAXPOOL, FUSENET, "single"),
             diff_spec("S2", f"{MAXPOOL} vs {FUSENET}, fused", MAXPOOL, FUSENET, "fused")]
    for variant in MULTI_VIEW:
        specs.append(diff_spec(f"S{len(specs) + 1}", f"{variant} vs {MONO}, single view",
                               variant, MONO, "single"))
    starts = sorted(m for g, m in entities if g == "start") or [START]
    for start in starts:
        for model in ordered_models(m for g, m in entities if g == "main") or MODEL_ORDER[1:]:
            specs.append(diff_spec(f"S{len(specs) + 1}", f"{model} vs the {start}, single view",
                                   model, start, "single", group_b="start"))
    return specs


def model_rank(model):
    return (MODEL_ORDER.index(model), "") if model in MODEL_ORDER else (len(MODEL_ORDER), model)


def ordered_models(models):
    return sorted(set(models), key=model_rank)


def entities_of(runs):
    """(group, model) -> indices of its runs, ordered by seed, for the main and start groups."""
    entities = {}
    for i, run in enumerate(runs):
        if run["group"] in ("main", "start"):
            entities.setdefault((run["group"], run["model"]), []).append(i)
    for members in entities.values():
        members.sort(key=lambda i: runs[i]["seed"])
    return entities


def ablation_pairs(runs):
    """(ablation run index, main run index or None) for every ablation run."""
    main = {(r["model"], r["seed"]): i for i, r in enumerate(runs) if r["group"] == "main"}
    pairs = [(i, main.get((r["model"], r["seed"]))) for i, r in enumerate(runs)
             if r["group"] == "ablation"]
    return sorted(pairs, key=lambda p: (model_rank(runs[p[0]]["model"]),
                                        runs[p[0]]["ablation"], runs[p[0]]["world"],
                                        runs[p[0]]["seed"]))


def bootstrap(runs, entities, specs, pairs, replicates, seed):
    """B replicate values per measured spec and per matched ablation pair (see the module
    docstring). Deterministic for a given seed: per replicate one keyframe draw, then one
    seed draw per entity in sorted order."""
    rng = random.Random(seed)
    K = len(runs[0]["classes"])
    keyframes = range(len(runs[0]["keyframes"]))
    needed = [(i, s) for members in entities.values() for i in members for s in SETS]
    needed += [(a, "single") for a, m in pairs if m is not None]
    needed = sorted(set(needed))
    order = sorted(entities)
    spec_values = [[] for _ in specs]
    pair_values = [[] for _ in pairs]
    for _ in range(replicates):
        draw = rng.choices(keyframes, k=len(keyframes))
        miou = {(i, s): mean_iou_of_stats(summed_stats(runs[i]["stats"][s], draw), K)
                for i, s in needed}
        means = {}
        for key in order:
            members = entities[key]
            picks = rng.choices(members, k=len(members))
            for s in SETS:
                means[key, s] = mean([miou[i, s] for i in picks])
        for spec, out in zip(specs, spec_values):
            out.append(spec["fn"](means))
        for (a, m), out in zip(pairs, pair_values):
            if m is not None:
                out.append(miou[a, "single"] - miou[m, "single"])
    return spec_values, pair_values


def interval_pp(values):
    v = sorted(values)
    return [100 * percentile(v, 0.025), 100 * percentile(v, 0.975)]


def verdict_of(interval):
    if interval[0] > 0:
        return "reproduced"
    if interval[1] < 0:
        return "contradicted"
    return "inconclusive"


def point_means(runs, entities):
    return {(key, s): mean([runs[i]["miou"][s] for i in members])
            for key, members in entities.items() for s in SETS}


def claim_object(spec, runs, entities, points, values):
    models = []
    for group, model in spec["needs"]:
        members = entities.get((group, model), [])
        entry = {"model": model, "group": group, "seeds": len(members),
                 "seed_values": [runs[i]["seed"] for i in members]}
        for s in SETS:
            entry[f"{s}_mean_iou"] = 100 * points[(group, model), s] if members else None
        models.append(entry)
    obj = {"id": spec["id"], "claim": spec["claim"], "definition": spec["definition"]}
    missing = [m for m in models if not m["seeds"]]
    if missing:
        obj.update(difference=None, interval=None, verdict="not measured",
                   reason="no runs of " + ", ".join(f"{m['model']} (group {m['group']})"
                                                     for m in missing),
                   models=models)
        return obj
    interval = interval_pp(values)
    obj.update(difference=100 * spec["fn"](points), interval=interval,
               verdict=verdict_of(interval), seeds=min(m["seeds"] for m in models),
               models=models)
    single = [m["model"] for m in models if m["seeds"] == 1]
    if len(single) == len(models):
        obj["note"] = "one seed per model: the interval covers test keyframes only"
    elif single:
        obj["note"] = (", ".join(single) + " has one seed: the interval covers its test "
                       "keyframes only, not its seed variation")
    return obj


def measured(spec, entities):
    return all(key in entities for key in spec["needs"])


def evaluate_claims(runs, replicates, seed):
    entities = entities_of(runs)
    main_specs, second_specs = claim_specs(), secondary_specs(entities)
    specs = [s for s in main_specs + second_specs if measured(s, entities)]
    pairs = ablation_pairs(runs)
    spec_values, pair_values = bootstrap(runs, entities, specs, pairs, replicates, seed)
    values = {id(s): v for s, v in zip(specs, spec_values)}
    points = point_means(runs, entities)
    claims = [claim_object(s, runs, entities, points, values.get(id(s))) for s in main_specs]
    secondary = [claim_object(s, runs, entities, points, values.get(id(s)))
                 for s in second_specs]
    ablations = [ablation_object(runs, a, m, v) for (a, m), v in zip(pairs, pair_values)]
    return claims, secondary, ablations


def ablation_object(runs, a, m, values):
    run = runs[a]
    obj = {"model": run["model"], "seed": run["seed"], "ablation": run["ablation"],
           "world": run["world"], "iterations": run["summary"]["iterations"],
           "single_mean_iou": 100 * run["miou"]["single"],
           "fused_mean_iou": 100 * run["miou"]["fused"], "main_run": m is not None}
    if m is None:
        obj.update(delta_single_mean_iou=None, delta_single_interval=None,
                   delta_fused_mean_iou=None)
    else:
        obj.update(delta_single_mean_iou=100 * (run["miou"]["single"] - runs[m]["miou"]["single"]),
                   delta_single_interval=interval_pp(values),
                   delta_fused_mean_iou=100 * (run["miou"]["fused"] - runs[m]["miou"]["fused"]))
    return obj


# ---------------------------------------------------------------------------- results

def run_object(run):
    obj = {k: run[k] for k in ("model", "seed", "world", "group", "ablation")}
    obj.update(run["summary"])
    for s in SETS:
        obj[s] = {k: run["scores"][s][k] for k in SCORES}
    obj.update(run["given_paths"])
    return obj


def score_summary(values):
    values = [v for v in values if v is not None]
    if not values:
        return None
    return {"n": len(values), "mean": mean(values),
            "std": statistics.stdev(values) if len(values) > 1 else None}


def group_rank(group):
    return GROUPS.index(group)


def summaries(runs):
    groups = {}
    for run in runs:
        groups.setdefault((run["group"], run["model"], run["ablation"], run["world"]),
                          []).append(run)
    out = []
    for (group, model, ablation, world) in sorted(
            groups, key=lambda k: (group_rank(k[0]), model_rank(k[1]), k[2], k[3])):
        members = sorted(groups[group, model, ablation, world], key=lambda r: r["seed"])
        its = [r["summary"]["iterations"] for r in members]
        reasons = {}
        for r in members:
            reasons[r["summary"]["stop_reason"]] = reasons.get(r["summary"]["stop_reason"], 0) + 1
        entry = {"group": group, "model": model, "ablation": ablation, "world": world,
                 "runs": len(members), "seeds": [r["seed"] for r in members],
                 "iterations": {"mean": mean(its), "min": min(its), "max": max(its)},
                 "labelled_keyframe_presentations": {"mean": mean(
                     [r["summary"]["labelled_keyframe_presentations"] for r in members])},
                 "training_seconds": {"mean": mean(
                     [r["summary"]["training_seconds"] for r in members])},
                 "stop_reasons": dict(sorted(reasons.items(), key=lambda kv: (-kv[1], kv[0])))}
        for s in SETS:
            entry[s] = {k: score_summary([r["scores"][s][k] for r in members]) for k in SCORES}
        out.append(entry)
    return out


# ---------------------------------------------------------------------------- markdown

DASH = "—"


def pct_cell(summary):
    if summary is None:
        return DASH
    if summary["std"] is None:
        return f"{100 * summary['mean']:.2f}"
    return f"{100 * summary['mean']:.2f} ± {100 * summary['std']:.2f}"


def pp(v):
    return DASH if v is None else f"{v:+.2f}"


def interval_cell(iv):
    return DASH if iv is None else f"[{iv[0]:+.2f}, {iv[1]:+.2f}]"


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def main_table(summary):
    rows = []
    for e in summary:
        if e["group"] == "ablation":
            continue
        it = e["iterations"]
        its = f"{it['mean']:.0f}" if it["min"] == it["max"] else \
            f"{it['mean']:.0f} ({it['min']}–{it['max']})"
        reasons = ", ".join(f"{k} {n}" for k, n in e["stop_reasons"].items())
        row = [e["model"], e["runs"], its,
               f"{e['labelled_keyframe_presentations']['mean']:.0f}", reasons]
        for s in SETS:
            row += [pct_cell(e[s][k]) for k in SCORES]
        rows.append(row)
    header = ["model", "runs", "iterations (mean, range)", "labelled-keyframe presentations",
              "stop reasons", "single pixel acc.", "single class acc.", "single mIoU",
              "single consistency", "fused pixel acc.", "fused class acc.", "fused mIoU",
              "fused consistency"]
    return table(header, rows)


def claims_table(claims):
    """The claims' table; notes (one seed) as footnotes below it."""
    rows, notes = [], []
    for c in claims:
        verdict = c["verdict"] + (f" ({c['reason']})" if c.get("reason") else "")
        if c.get("note"):
            if c["note"] not in notes:
                notes.append(c["note"])
            verdict += f" [{notes.index(c['note']) + 1}]"
        rows.append([c["id"], c["claim"], pp(c["difference"]), interval_cell(c["interval"]),
                     verdict])
    text = table(["#", "claim", "difference (pp)", "95% interval", "verdict"], rows)
    return text + "".join(f"\n\n[{n}] {note}." for n, note in enumerate(notes, 1))


def ablation_table(ablations):
    rows = []
    for a in ablations:
        delta = pp(a["delta_single_mean_iou"])
        if a["delta_single_interval"] is not None:
            delta += " " + interval_cell(a["delta_single_interval"])
        rows.append([a["model"], a["ablation"], a["seed"], a["iterations"],
                     f"{a['single_mean_iou']:.2f}", f"{a['fused_mean_iou']:.2f}", delta,
                     pp(a["delta_fused_mean_iou"])])
    return table(["model", "ablation", "seed", "iterations", "single mIoU", "fused mIoU",
                  "Δ single mIoU vs main (same model, same seed) [95% interval]",
                  "Δ fused mIoU"], rows)


def markdown(results, claims):
    head = f"Study results: protocol {results['protocol']}, world {results['world']}"
    if results["commit"]:
        head += f", commit {results['commit']}"
    if results["date"]:
        head += f", {results['date']}"
    parts = [head + ".", "",
             "Scores in %: mean ± sample standard deviation over seeds (the mean alone for one "
             "run). Differences in percentage points (pp) of mIoU; " + claims["interval"] + ".",
             "", "### Main comparison", "", main_table(results["summary"]), "",
             "### Claims", "", claims_table(claims["claims"]), "",
             "### Secondary comparisons", "", claims_table(claims["secondary"]), ""]
    if results["ablations"]:
        parts += ["### Ablations", "",
                  "Each ablation run against the main run of the same model and seed; the "
                  "interval: paired bootstrap over test keyframes only, "
                  f"B={claims['replicates']}.", "", ablation_table(results["ablations"]), ""]
    return "\n".join(parts)


# ---------------------------------------------------------------------------- main

def write_atomically(out_dir, files):
    """Each file to a temporary file in out_dir, then os.replace; nothing left on failure."""
    os.makedirs(out_dir, exist_ok=True)
    temps = []
    try:
        for name, text in files.items():
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=out_dir)
            temps.append((tmp, os.path.join(out_dir, name)))
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
            # mkstemp makes the file private (0600): the outputs get the umask's mode, as
            # any file the user writes.
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        for tmp, final in temps:
            os.replace(tmp, final)
    finally:
        for tmp, _ in temps:
            if os.path.exists(tmp):
                os.remove(tmp)


def dumps(obj):
    return json.dumps(obj, indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def build(args):
    protocol, world, runs = read_manifest(args.manifest)
    for run in runs:
        load_run(run)
    check_same_test_set(runs, args.manifest)
    claims, secondary, ablations = evaluate_claims(runs, args.bootstrap, args.seed)
    # Where these numbers came from (each run's report.json carries the tools' own).
    with open(args.manifest, "rb") as f:
        manifest_hash = hashlib.sha256(f.read()).hexdigest()
    provenance = {"commit": args.commit or "unknown",
                  "command_line": shlex.join([os.path.basename(sys.argv[0])] + list(args.argv)),
                  "manifest_sha256": manifest_hash}
    results = {"provenance": provenance,
               "protocol": protocol, "world": world, "commit": args.commit, "date": args.date,
               "runs": [run_object(r) for r in runs], "summary": summaries(runs),
               "ablations": ablations}
    claims_doc = {
        "provenance": provenance,
        "protocol": protocol, "world": world, "commit": args.commit, "date": args.date,
        "score": "mean over seeds of each run's mIoU (its confusions summed over the test "
                 "keyframes); differences in percentage points",
        "interval": "95% percentile bootstrap over seeds (resampled per model) and test "
                    "keyframes (resampled jointly, paired across models), "
                    f"B={args.bootstrap}",
        "replicates": args.bootstrap, "bootstrap_seed": args.seed,
        "keyframes": len(runs[0]["keyframes"]),
        "verdicts": "reproduced: interval above 0; contradicted: below 0; else inconclusive",
        "claims": claims, "secondary": secondary}
    return {"results.json": dumps(results), "claims.json": dumps(claims_doc),
            "results.md": markdown(results, claims_doc)}


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--manifest", required=True, help="the study's manifest (JSON)")
    p.add_argument("--out", required=True, help="folder for results.json, claims.json, results.md")
    p.add_argument("--bootstrap", type=int, default=2000, help="bootstrap replicates B")
    p.add_argument("--seed", type=int, default=0, help="seed of the bootstrap's random draws")
    p.add_argument("--commit", default=None, help="commit of the code that ran the study")
    p.add_argument("--date", default=None, help="date of the study, YYYY-MM-DD")
    args = p.parse_args(argv)
    args.argv = sys.argv[1:] if argv is None else list(argv)
    if args.bootstrap < 1:
        p.error("--bootstrap must be at least 1")
    if args.date is not None and not re.fullmatch(r"\d{4}-\d{2}-\d{2}", args.date):
        p.error(f"--date must be YYYY-MM-DD, got {args.date!r}")
    return args


def main(argv=None):
    args = parse_args(argv)
    try:
        files = build(args)
    except StudyError as e:
        print(f"study_report: error: {e}", file=sys.stderr)
        return 2
    try:
        write_atomically(args.out, files)
    except OSError as e:
        print(f"study_report: error: cannot write to {args.out}: {e}", file=sys.stderr)
        return 2
    print(f"study_report: wrote {', '.join(os.path.join(args.out, f) for f in files)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
