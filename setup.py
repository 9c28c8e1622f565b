"""ament_python distribution holding the ROS-free core (sfp_ros) and the simulator (sim_bridge)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "sfp_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=["sfp_ros", "sfp_ros.*", "sim_bridge", "sim_bridge.*"]),
    package_data={"sim_bridge": ["assets/*.xml"], "sfp_ros": ["checkpoints/*.safetensors"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="sfp_ros developers",
    maintainer_email="sfp_ros@example.com",
    description="Streaming Flow Policy for the Franka Research 3 on ROS 2 Jazzy",
    license="MIT",
    entry_points={
        "console_scripts": [
            "toy_demo = sfp_ros.toy.demo:main",
            "collect = sim_bridge.collect:main",
            "expert_success = sim_bridge.run_expert:main",
            "sim_rtf = sim_bridge.benchmark_rtf:main",
            "sim_bridge = sfp_ros.nodes.entry:sim_bridge",
            "policy_node = sfp_ros.nodes.entry:policy_node",
            "gripper_adapter = sfp_ros.nodes.gripper_adapter:main",
            "sim_demo = sfp_ros.demo:main",
            "train = sfp_ros.policy.train:main",
            "evaluate = sfp_ros.evaluation.evaluate:main",
            "report = sfp_ros.evaluation.report:main",
            "performance = sfp_ros.evaluation.performance:main",
        ],
    },
)
