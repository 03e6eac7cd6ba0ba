from glob import glob

from setuptools import find_packages, setup

package_name = "ubot5_force"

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
    description="Endpoint force estimator and kinematic-conditioning tools for the uBot-5 arms.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "conditioning_node = ubot5_force.conditioning_node:main",
            "force_estimator_node = ubot5_force.force_estimator_node:main",
        ],
    },
)
