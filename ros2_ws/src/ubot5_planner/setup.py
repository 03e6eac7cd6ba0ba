from glob import glob

from setuptools import find_packages, setup

package_name = "ubot5_planner"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="uBot-5 ROS maintainers",
    maintainer_email="maintainers@ubot5-ros.dev",
    description="Harmonic-function maze planner and the touch navigator (thesis chapter 5).",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "navigator_node = ubot5_planner.navigator_node:main",
            "planner_node = ubot5_planner.planner_node:main",
        ],
    },
)
