"""The ops as a Python package, from a copy of ops/ alone: `pip install
--no-build-isolation --target SITE` (the standalone ops build, against the torch that runs
this script), then a new interpreter that imports mvcnet_ops from SITE and runs every op
forward and backward against stock PyTorch (test_ops.py --package). Run by ctest:
test_ops_package.py OPS_SOURCE_DIR TEST_OPS_PY."""
import os
import shutil
import subprocess
import sys
import tempfile


def main(ops_source, test_ops):
    with tempfile.TemporaryDirectory(prefix="mvcnet_ops_package_") as tmp:
        # Only ops/ (nothing else of the project is needed), so the source tree stays clean.
        src = os.path.join(tmp, "ops")
        shutil.copytree(ops_source, src, ignore=shutil.ignore_patterns("build*", "*.egg-info"))
        site = os.path.join(tmp, "site")
        env = dict(os.environ, MAX_JOBS=os.environ.get("MAX_JOBS", str(os.cpu_count() or 1)))
        subprocess.check_call(
            [sys.executable, "-m", "pip", "install", "--no-build-isolation", "--no-deps",
             "--no-index", "--target", site, src],
            env=env,
        )
        assert os.path.isfile(os.path.join(site, "mvcnet_ops", "lib", "libmvcnet_ops.so"))
        # A new interpreter, outside the source tree, that finds the package only in SITE.
        env = dict(os.environ, PYTHONPATH=site)
        subprocess.check_call([sys.executable, test_ops, "--package", site], cwd=tmp, env=env)
    print("python ops package test: installed, imported and checked")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
