"""ament_python distribution holding the ROS-free core (sfp_ros) and the simulator (sim_bridge)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "sfp_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=["sfp_ros", "sfp_ros.*", "sim_bridge", "sim_bridge.*"]),
    package_data={"sfp_ros": ["checkpoints/*.safetensors", "robot/assets/*.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        # the executables `ros2 run` finds: plain scripts (see bin/policy_node) so that both
        # colcon build and colcon build --symlink-install keep their `env python3` shebang
        (f"lib/{PACKAGE}", sorted(glob("bin/*"))),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="sfp_ros developers",
    maintainer_email="sfp_ros@example.com",
    description="Streaming Flow Policy for the Franka Research 3 on ROS 2 Jazzy",
    license="MIT",
)
