"""Build script of the virtual_kc ROS 2 package (build type ament_python).

colcon runs this file (`setup.py install ...`) from the package directory; `make venv` uses it
for an editable install. The YAML files are globbed at build time, so a new file in config/,
test_sequences/ or studies/ is installed without touching this file.
"""
from glob import glob
import os
import subprocess
import sys

from setuptools import find_packages, setup
from setuptools.command.develop import develop as _develop
from setuptools.command.install_lib import install_lib as _install_lib

PACKAGE = "virtual_kc"


def _package_xml_version():
    """The version in package.xml: the one source of the package's version (virtual_kc/__init__.py
    reads the same file, or this build's metadata where package.xml is not beside the package)."""
    import re
    here = os.path.dirname(os.path.abspath(__file__))
    with open(os.path.join(here, "package.xml"), encoding="utf-8") as f:
        return re.search(r"<version>\s*([^<\s]+)\s*</version>", f.read()).group(1)


VERSION = _package_xml_version()


def _yaml_files(folder):
    # Relative paths, as setuptools wants them: colcon and pip run setup.py from this directory.
    return sorted(p for p in glob(os.path.join(folder, "*.yaml")) if os.path.isfile(p))


data_files = [
    # ament index marker: makes `ros2 run`, `ros2 pkg` and get_package_share_directory find us
    ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
    ("share/" + PACKAGE, ["package.xml"]),
]
for _kind in ("config", "test_sequences", "studies"):
    _files = _yaml_files(_kind)
    if _files:
        data_files.append(("share/%s/%s" % (PACKAGE, _kind), _files))
# the Foxglove layout of the rig's topics and recordings (docs/foxglove.md)
_layouts = sorted(p for p in glob(os.path.join("foxglove", "*.json")) if os.path.isfile(p))
if _layouts:
    data_files.append(("share/%s/foxglove" % PACKAGE, _layouts))


def compile_kernels(command, site):
    """Compile the solver kernel into the numba cache of the package imported from ``site`` (the
    folder that holds ``virtual_kc/``): ~30 s once per build, so that the first ``ros2 run
    virtual_kc rig`` loads it instead of compiling. Returns the cache files it added.

    numba keys the cache by the content of kernel.py, the numba version, the Python version and
    the CPU (virtual_kc/apps/kernel_cache.py), so it serves this machine's build; elsewhere
    the first run compiles, and says so. VIRTUAL_KC_NO_KERNEL_CACHE=1 skips this step (e.g.
    when building for another machine). A failure here warns and never fails the build."""
    if os.environ.get("VIRTUAL_KC_NO_KERNEL_CACHE", "") not in ("", "0"):
        return []
    site = os.path.abspath(site)
    model = os.path.abspath(os.path.join("config", "double_wishbone.yaml"))
    cache = os.path.join(site, PACKAGE, "solver", "__pycache__")
    before = set(glob(os.path.join(cache, "*.nb[ic]")))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([site] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    # cwd = site: `python -m` puts it first on sys.path, so the copy there is imported (and
    # cached), not another one on the path
    proc = subprocess.run([sys.executable, "-m", PACKAGE + ".apps.kernel_cache", "--model", model],
                          cwd=site, env=env, stdin=subprocess.DEVNULL, capture_output=True, text=True)
    text = (proc.stdout + proc.stderr).strip()
    if proc.returncode != 0:
        command.warn("could not compile the solver kernel now (the first run will): " + text[-600:])
    elif text:
        command.announce(text.splitlines()[-1], level=2)
    return sorted(set(glob(os.path.join(cache, "*.nb[ic]"))) - before)


class install_lib(_install_lib):
    """Install the Python package, then compile the solver kernel into the installed copy's numba
    cache (``<site-packages>/virtual_kc/solver/__pycache__``): see :func:`compile_kernels`."""

    def run(self):
        super().run()
        self._kernel_cache = compile_kernels(self, self.install_dir)

    def get_outputs(self):
        # recorded (--record) with the rest of the install
        return super().get_outputs() + list(getattr(self, "_kernel_cache", []))


class develop(_develop):
    """``colcon build --symlink-install`` runs ``setup.py develop`` (no install_lib): the package
    is imported from the build folder's link to the sources, so the kernel is compiled into the
    sources' numba cache (``virtual_kc/solver/__pycache__``), as ``make venv`` does for a
    checkout: see :func:`compile_kernels`."""

    def run(self):
        super().run()
        if not self.uninstall:
            compile_kernels(self, self.egg_path or os.getcwd())


setup(
    name=PACKAGE,
    cmdclass={"install_lib": install_lib, "develop": develop},
    version=VERSION,
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    # the Fast DDS participant profile of the rig and replay (virtual_kc/ros/discovery.py) and the
    # C source of the K&C map FMU (virtual_kc/maps/fmu.py compiles it at export)
    package_data={PACKAGE + ".ros": ["*.xml"], PACKAGE + ".maps": ["*.c", "*.h"]},
    data_files=data_files,
    zip_safe=False,
    maintainer="virtual_kc maintainers",
    description="Virtual K&C (kinematics and compliance) rig for passenger-car suspensions",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "rig = virtual_kc.ros.rig:main",
            "replay = virtual_kc.ros.replay:main",
            "virtual-kc = virtual_kc.cli:main",
        ],
    },
)
