from glob import glob

from setuptools import find_packages, setup

package_name = "ubot5_grasp"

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
    description="Bimanual grasp-by-probing action server (thesis chapter 6) for the uBot-5.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "grasp = ubot5_grasp.grasp_node:main",
            "grasp_client = ubot5_grasp.grasp_client:main",
        ],
    },
)
