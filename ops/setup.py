"""The mvcnet ops as a Python package, built against the torch it is installed beside.

    python3 -m pip install --no-build-isolation ./ops          # or --target DIR

The build is ops/CMakeLists.txt (the standalone ops build) configured with the installed
torch's CMake package (torch.utils.cmake_prefix_path): only that torch and a compiler
are needed. With a CUDA torch and nvcc the CUDA kernels are built too
(MVCNET_OPS_CUDA=AUTO, the default; set MVCNET_OPS_CUDA=OFF or ON to decide). The
libraries go into the package (mvcnet_ops/lib/); `import mvcnet_ops` loads them, which
registers torch.ops.mvcnet.*.
"""
import os
import shutil
import subprocess

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext


class CMakeExtension(Extension):
    def __init__(self, name):
        super().__init__(name, sources=[])


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        import torch

        here = os.path.dirname(os.path.abspath(__file__))
        build = os.path.abspath(os.path.join(self.build_temp, "cmake"))
        package = os.path.join(os.path.abspath(self.build_lib), "mvcnet_ops")
        os.makedirs(build, exist_ok=True)
        configure = [
            "cmake", "-S", here, "-B", build,
            "-DCMAKE_BUILD_TYPE=Release",
            "-DCMAKE_INSTALL_PREFIX=" + package,
            "-DMVCNET_OPS_CUDA=" + os.environ.get("MVCNET_OPS_CUDA", "AUTO"),
        ]
        # A pip-installed torch carries its CMake package; Debian's python3-torch does not
        # (libtorch-dev installs it system-wide, for the same libtorch), so CMake's own
        # search finds that one.
        prefix = torch.utils.cmake_prefix_path
        if os.path.isfile(os.path.join(prefix, "Torch", "TorchConfig.cmake")):
            configure.append("-DCMAKE_PREFIX_PATH=" + prefix)
        if shutil.which("ninja"):
            configure += ["-G", "Ninja"]
        jobs = os.environ.get("MAX_JOBS", str(os.cpu_count() or 1))
        subprocess.check_call(configure)
        subprocess.check_call(["cmake", "--build", build, "--parallel", jobs])
        subprocess.check_call(["cmake", "--install", build])


setup(
    name="mvcnet_ops",
    version="0.9.0",
    description="The warping and multi-view pooling ops of MVCNet (Ma et al., IROS 2017) "
    "for PyTorch: CPU kernels, CUDA kernels, a composite path for every other device",
    license="MIT",
    packages=["mvcnet_ops"],
    package_dir={"": "python"},
    ext_modules=[CMakeExtension("mvcnet_ops.lib")],
    cmdclass={"build_ext": CMakeBuild},
    python_requires=">=3.8",
    zip_safe=False,
)
