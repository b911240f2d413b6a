"""Build script of the virtual_kc ROS 2 package (build type ament_python).

colcon runs this file (`setup.py install ...`) from the package directory; `make venv` uses it
for an editable install. The YAML files are globbed at build time, so a new file in config/,
test_sequences/ or studies/ is installed without touching this file.
"""
from glob import glob
import os

from setuptools import find_packages, setup

PACKAGE = "virtual_kc"
# Keep in sync with package.xml and virtual_kc/__init__.py (tests/test_install_layout.py checks).
VERSION = "0.1.0"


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

setup(
    name=PACKAGE,
    version=VERSION,
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    # the Fast DDS participant profile of the rig and replay (virtual_kc/ros/discovery.py)
    package_data={PACKAGE + ".ros": ["*.xml"]},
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
