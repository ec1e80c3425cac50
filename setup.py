from glob import glob

from setuptools import find_packages, setup

package_name = "rotor_dynamics"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={package_name: ["data/*.csv", "data/*.c81", "data/README.md"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml", "LICENSE"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
    ],
    # ROS packages (rclpy, message packages) are deliberately absent: rosdep provides them
    # through package.xml; in a plain venv they come from requirements-ros.txt.
    install_requires=["setuptools", "numpy>=1.24", "pyyaml>=6", "rosbags>=0.11", "numba>=0.58",
                      "matplotlib>=3.6", "dask[distributed]>=2024.1", "rainflow>=3.2",
                      "tqdm>=4.60"],
    zip_safe=True,
    maintainer="rotor_dynamics maintainers",
    maintainer_email="rotor-dynamics@example.com",
    description="Flap-lag dynamics of articulated rotor blades (NASA TM-100023) for ROS 2",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "rotor_dynamics_node = rotor_dynamics.node:main",
            "rotor-dynamics-eval = rotor_dynamics.evaluate:main",
            "rotor-dynamics-demo = rotor_dynamics.demo:main",
            "rotor-dynamics-urdf = rotor_dynamics.urdf:main",
            "rotor-dynamics-modes = rotor_dynamics.modes:main",
            "rotor-dynamics-batch = rotor_dynamics.batch:main",
        ],
    },
)
