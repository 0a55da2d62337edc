"""Tests scripts/study_report.py on small synthetic studies built in a temporary folder:
the scores against hand-computed values, the claims' verdicts on constructed models,
the input checks (exit status 2, nothing written) and determinism. Standard library only;
run as `python3 tests/python/test_study_report.py` (exit status 0 on success)."""
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.normpath(os.path.join(HERE, "..", "..", "scripts", "study_report.py"))
_spec = importlib.util.spec_from_file_location("study_report", SCRIPT)
sr = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sr)

CLASSES = ["wall", "floor", "chair"]
K = len(CLASSES)
KEYFRAMES = [f"scene{i:02d}_kf{i % 3}" for i in range(10)]
B = 300


def keyframe_matrix(correct):
    """Each class: 100 pixels, `correct` right, 5 unlabelled, the rest the next class."""
    m = []
    for i in range(K):
        row = [0] * (K + 1)
        row[0] = 5
        row[i + 1] = correct
        row[(i + 1) % K + 1] = 95 - correct
        m += row
    return m


def base(seed, k):
    """A seed- and keyframe-dependent number of correct pixels per class (50..62)."""
    return 50 + (3 * k + 5 * seed) % 13


def quality(offset):
    """quality(seed, k, set) -> correct pixels; fusion adds 6 everywhere."""
    return lambda seed, k, s: base(seed, k) + offset + (6 if s == "fused" else 0)


def write_json(path, obj):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        json.dump(obj, f)


def write_run(root, name, seed, q, keyframes=KEYFRAMES):
    """A run's summary.json, report.json and confusions.json under root/name/seedN."""
    folder = os.path.join(root, name.replace(" ", "_"), f"seed{seed}")
    conf = {"classes": CLASSES, "sets": {}}
    sets = {}
    for s in sr.SETS:
        mats = {kf: keyframe_matrix(q(seed, k, s)) for k, kf in enumerate(keyframes)}
        conf["sets"][s] = mats
        total = [sum(col) for col in zip(*mats.values())]
        sets[s] = dict(sr.scores(total, K), pixels=sum(total), consistency=0.9)
    write_json(os.path.join(folder, "confusions.json"), conf)
    write_json(os.path.join(folder, "report.json"),
               {"method": name, "images": len(keyframes), "classes": CLASSES, "sets": sets})
    write_json(os.path.join(folder, "summary.json"),
               {"iterations": 1000 + 100 * seed, "labelled_keyframe_presentations": 4000,
                "stop_reason": "plateau" if seed % 2 == 0 else "cap", "best_iteration": 900,
                "training_seconds": 12.5})
    rel = os.path.relpath(folder, root)
    return {"train_summary": os.path.join(rel, "summary.json"),
            "report": os.path.join(rel, "report.json"),
            "confusions": os.path.join(rel, "confusions.json")}


def write_study(root, models, seeds=(0, 1, 2), start=True, ablations=()):
    """models: {name: offset}; start: a one-seed starting network (offset -10);
    ablations: (model, seed, label, offset as in models). Returns the manifest's path."""
    runs = []
    if start:
        runs.append(dict(model=sr.START, seed=0, group="start", ablation="", world="sparse",
                         **write_run(root, "start", 0, quality(-10))))
    for name, offset in models.items():
        for seed in seeds:
            runs.append(dict(model=name, seed=seed, group="main", ablation="", world="sparse",
                             **write_run(root, name, seed, quality(offset))))
    for name, seed, label, offset in ablations:
        runs.append(dict(model=name, seed=seed, group="ablation", ablation=label,
                         world="sparse",
                         **write_run(root, f"{name}-{label}", seed, quality(offset))))
    path = os.path.join(root, "manifest.json")
    write_json(path, {"protocol": "v2", "world": "sparse", "runs": runs})
    return path


def run_script(manifest, out, *extra):
    p = subprocess.run([sys.executable, SCRIPT, "--manifest", manifest, "--out", out,
                        "--bootstrap", str(B), *extra], capture_output=True, text=True)
    return p.returncode, p.stderr


def load(out, name):
    with open(os.path.join(out, name)) as f:
        return json.load(f)


ALL = {sr.FUSENET: -3, sr.MONO: 0, sr.AUGMENT: 5, sr.BAYESIAN: 8, sr.MAXPOOL: 20}


class Scores(unittest.TestCase):
    def test_hand_computed(self):
        # K=2: row 1 (true class 1) = [none 1, pred1 3, pred2 1], row 2 = [0, 2, 4].
        # rows 5, 6; columns (predicted 1, 2) 5, 5; pixels 11.
        # pixel acc 7/11; class acc (3/5 + 4/6)/2 = 19/30;
        # IoU1 = 3/(5+5-3) = 3/7, IoU2 = 4/(6+5-4) = 4/7, mIoU = 1/2.
        s = sr.scores([1, 3, 1, 0, 2, 4], 2)
        self.assertAlmostEqual(s["pixel_accuracy"], 7 / 11, places=15)
        self.assertAlmostEqual(s["class_accuracy"], 19 / 30, places=15)
        self.assertAlmostEqual(s["mean_iou"], 0.5, places=15)
        # K=3, class 3 absent from truth and prediction: left out of both means.
        s = sr.scores([1, 3, 1, 0, 0, 2, 4, 0, 0, 0, 0, 0], 3)
        self.assertAlmostEqual(s["mean_iou"], 0.5, places=15)
        self.assertAlmostEqual(s["class_accuracy"], 19 / 30, places=15)
        # K=3, class 3 only predicted (1 pixel of true class 1): IoU3 = 0 is counted.
        # row1 = 6, col1 = 5: IoU1 = 3/8; IoU2 = 4/7; mIoU = (3/8 + 4/7 + 0)/3 = 53/168;
        # class acc over the two present classes (3/6 + 4/6)/2 = 7/12.
        s = sr.scores([1, 3, 1, 1, 0, 2, 4, 0, 0, 0, 0, 0], 3)
        self.assertAlmostEqual(s["mean_iou"], 53 / 168, places=15)
        self.assertAlmostEqual(s["class_accuracy"], 7 / 12, places=15)
        self.assertAlmostEqual(s["pixel_accuracy"], 7 / 12, places=15)
        self.assertEqual(sr.scores([0] * 12, 3),
                         {"pixel_accuracy": 0.0, "class_accuracy": 0.0, "mean_iou": 0.0})

    def test_stats_sum_over_keyframes(self):
        # Summing the per-keyframe stats (with repeats) = the stats of the summed matrix.
        a, b = keyframe_matrix(50), keyframe_matrix(70)
        stats = [sr.keyframe_stats(a, K), sr.keyframe_stats(b, K)]
        total = [x + 2 * y for x, y in zip(a, b)]
        self.assertEqual(sr.summed_stats(stats, [0, 1, 1]), list(sr.keyframe_stats(total, K)))
        self.assertEqual(sr.mean_iou_of_stats(sr.summed_stats(stats, [0, 1, 1]), K),
                         sr.scores(total, K)["mean_iou"])

    def test_percentile(self):
        v = [float(i) for i in range(11)]
        self.assertEqual(sr.percentile(v, 0.025), 0.25)
        self.assertEqual(sr.percentile(v, 0.975), 9.75)
        self.assertEqual(sr.percentile([3.0], 0.5), 3.0)


class Claims(unittest.TestCase):
    def study(self, models, **kw):
        tmp = tempfile.TemporaryDirectory()
        self.addCleanup(tmp.cleanup)
        manifest = write_study(tmp.name, models, **kw)
        return manifest, os.path.join(tmp.name, "out")

    def claims(self, models, **kw):
        manifest, out = self.study(models, **kw)
        rc, err = run_script(manifest, out, "--commit", "abc1234", "--date", "2024-05-01")
        self.assertEqual(rc, 0, err)
        return load(out, "claims.json"), out

    def test_clearly_better_is_reproduced(self):
        doc, out = self.claims(ALL)
        c = {x["id"]: x for x in doc["claims"]}
        for i in (1, 2, 3):
            self.assertEqual(c[i]["verdict"], "reproduced", c[i])
            lo, hi = c[i]["interval"]
            self.assertLessEqual(lo, c[i]["difference"])
            self.assertLessEqual(c[i]["difference"], hi)
        self.assertEqual(c[1]["seeds"], 3)
        self.assertNotIn("note", c[1])
        # The outputs are readable as any file the user writes (not mkstemp's 0600).
        umask = os.umask(0)
        os.umask(umask)
        for name in ("results.json", "claims.json", "results.md"):
            mode = os.stat(os.path.join(out, name)).st_mode & 0o777
            self.assertEqual(mode, 0o666 & ~umask, name)
        # The point estimate: mean over seeds of each run's mIoU over all keyframes.
        results = load(out, "results.json")
        miou = {m: [r["single"]["mean_iou"] for r in results["runs"]
                    if r["model"] == m and r["group"] == "main"] for m in (sr.MAXPOOL, sr.MONO)}
        expected = 100 * (sum(miou[sr.MAXPOOL]) / 3 - sum(miou[sr.MONO]) / 3)
        self.assertAlmostEqual(c[1]["difference"], expected, places=9)
        self.assertEqual(doc["interval"], "95% percentile bootstrap over seeds (resampled per "
                         "model) and test keyframes (resampled jointly, paired across models), "
                         f"B={B}")
        self.assertEqual(len(results["runs"]), 16)
        self.assertEqual([e["model"] for e in results["summary"]][:2], [sr.START, sr.FUSENET])
        mono = next(e for e in results["summary"] if e["model"] == sr.MONO)
        self.assertEqual(mono["runs"], 3)
        self.assertEqual(mono["stop_reasons"], {"plateau": 2, "cap": 1})
        self.assertEqual(mono["iterations"], {"mean": 1100, "min": 1000, "max": 1200})
        self.assertIsNotNone(mono["single"]["mean_iou"]["std"])
        sec = {x["claim"]: x for x in doc["secondary"]}
        self.assertEqual(sec[f"{sr.MAXPOOL} vs the {sr.START}, single view"]["verdict"],
                         "reproduced")
        self.assertEqual(sec[f"{sr.FUSENET} vs the {sr.START}, single view"]["verdict"],
                         "reproduced")
        with open(os.path.join(out, "results.md")) as f:
            md = f.read()
        self.assertIn("commit abc1234, 2024-05-01", md)
        for title in ("### Main comparison", "### Claims"):
            self.assertIn(title, md)
        self.assertLess(md.index(f"| {sr.START} |"), md.index(f"| {sr.FUSENET} |"))
        self.assertLess(md.index(f"| {sr.MONO} |"), md.index(f"| {sr.MAXPOOL} |"))
        self.assertIn("plateau 2, cap 1", md)

    def test_clearly_worse_is_contradicted(self):
        doc, _ = self.claims(dict(ALL, **{sr.MAXPOOL: -20}))
        c = {x["id"]: x for x in doc["claims"]}
        for i in (1, 2, 3):
            self.assertEqual(c[i]["verdict"], "contradicted", c[i])
            self.assertLess(c[i]["interval"][1], 0)

    def test_identical_models_are_inconclusive(self):
        doc, _ = self.claims(dict(ALL, **{sr.MAXPOOL: 0}))
        c = {x["id"]: x for x in doc["claims"]}
        self.assertEqual(c[1]["difference"], 0.0)
        lo, hi = c[1]["interval"]
        self.assertLessEqual(lo, 0)
        self.assertGreaterEqual(hi, 0)
        self.assertEqual(c[1]["verdict"], "inconclusive")
        self.assertEqual(c[3]["verdict"], "inconclusive")

    def test_missing_model_is_not_measured(self):
        models = dict(ALL)
        del models[sr.BAYESIAN]
        doc, out = self.claims(models, start=False)
        c = {x["id"]: x for x in doc["claims"]}
        self.assertEqual(c[2]["verdict"], "not measured")
        self.assertIn(sr.BAYESIAN, c[2]["reason"])
        self.assertIsNone(c[2]["interval"])
        self.assertEqual(c[1]["verdict"], "reproduced")
        starts = [x for x in doc["secondary"] if sr.START in x["claim"]]
        self.assertTrue(starts)
        self.assertTrue(all(x["verdict"] == "not measured" for x in starts))
        with open(os.path.join(out, "results.md")) as f:
            self.assertIn("not measured", f.read())

    def test_one_seed_covers_keyframes_only(self):
        doc, _ = self.claims(ALL, seeds=(0,))
        c = doc["claims"][0]
        self.assertEqual(c["seeds"], 1)
        self.assertIn("test keyframes only", c["note"])
        self.assertEqual(c["verdict"], "reproduced")

    def test_deterministic(self):
        manifest, out = self.study(ALL, ablations=[(sr.MAXPOOL, 0, "bn", 3)])
        outputs = []
        for n, seed in enumerate(("0", "0", "1")):
            rc, err = run_script(manifest, f"{out}{n}", "--seed", seed)
            self.assertEqual(rc, 0, err)
            with open(os.path.join(f"{out}{n}", "claims.json"), "rb") as f:
                doc = json.loads(f.read())
            # The command line names each run's own --out; everything else must repeat.
            self.assertIn(f"--out {out}{n}", doc["provenance"]["command_line"])
            del doc["provenance"]["command_line"]
            outputs.append(json.dumps(doc))
        self.assertEqual(outputs[0], outputs[1])
        self.assertNotEqual(outputs[0], outputs[2])

    def test_ablations(self):
        manifest, out = self.study(ALL, ablations=[(sr.MAXPOOL, 1, "model.batch_norm=batch", 24),
                                                   (sr.MONO, 7, "no main run", 0)])
        rc, err = run_script(manifest, out)
        self.assertEqual(rc, 0, err)
        abl = load(out, "results.json")["ablations"]
        self.assertEqual([a["model"] for a in abl], [sr.MONO, sr.MAXPOOL])
        mono, mp = abl
        self.assertIsNone(mono["delta_single_mean_iou"])
        self.assertGreater(mp["delta_single_mean_iou"], 0)
        self.assertGreater(mp["delta_single_interval"][0], 0)
        self.assertGreater(mp["delta_fused_mean_iou"], 0)
        with open(os.path.join(out, "results.md")) as f:
            md = f.read()
        self.assertIn("### Ablations", md)
        self.assertIn("| model.batch_norm=batch |", md)


class BadInput(unittest.TestCase):
    def setUp(self):
        tmp = tempfile.TemporaryDirectory()
        self.addCleanup(tmp.cleanup)
        self.root = tmp.name
        self.manifest = write_study(self.root, {sr.MONO: 0, sr.MAXPOOL: 20})
        self.out = os.path.join(self.root, "out")

    def edit(self, relpath, change):
        path = os.path.join(self.root, relpath)
        with open(path) as f:
            obj = json.load(f)
        change(obj)
        with open(path, "w") as f:
            json.dump(obj, f)
        return path

    def fails(self, *needles):
        rc, err = run_script(self.manifest, self.out)
        self.assertEqual(rc, 2, err)
        for needle in needles:
            self.assertIn(needle, err)
        return err

    def test_report_disagreeing_with_confusions(self):
        report = self.edit(os.path.join("MVCNet-Mono", "seed1", "report.json"),
                           lambda r: r["sets"]["fused"].update(
                               mean_iou=r["sets"]["fused"]["mean_iou"] + 0.01))
        confusions = os.path.join(os.path.dirname(report), "confusions.json")
        self.fails(report, confusions, "sets.fused.mean_iou")
        self.assertFalse(os.path.exists(self.out))

    def test_nothing_overwritten_on_error(self):
        os.makedirs(self.out)
        with open(os.path.join(self.out, "results.json"), "w") as f:
            f.write("old")
        self.edit(os.path.join("MVCNet-Mono", "seed0", "report.json"),
                  lambda r: r["sets"]["single"].update(mean_iou=0.0))
        self.fails("different evaluations")
        self.assertEqual(os.listdir(self.out), ["results.json"])
        with open(os.path.join(self.out, "results.json")) as f:
            self.assertEqual(f.read(), "old")

    def test_missing_summary_key(self):
        path = self.edit(os.path.join("MVCNet-MaxPool", "seed2", "summary.json"),
                         lambda s: s.pop("stop_reason"))
        self.fails(path, "'stop_reason'")
        self.assertFalse(os.path.exists(self.out))

    def test_missing_file(self):
        os.remove(os.path.join(self.root, "MVCNet-MaxPool", "seed2", "confusions.json"))
        self.fails(self.manifest, "MVCNet-MaxPool", "seed 2", "confusions")

    def test_other_keyframes(self):
        write_run(self.root, "MVCNet-Mono", 2, quality(0), keyframes=KEYFRAMES[:-1])
        self.fails("MVCNet-Mono", "seed 2", "keyframes")

    def test_bad_manifest_key(self):
        self.edit("manifest.json", lambda m: m["runs"][1].update(group="extra"))
        self.fails(self.manifest, "runs[1].group")


if __name__ == "__main__":
    unittest.main()
