from glob import glob

from setuptools import find_packages, setup

package_name = "ubot5_console"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["web/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="uBot-5 ROS maintainers",
    maintainer_email="maintainers@ubot5-ros.dev",
    description="Operator console: a web page (HTTP + WebSocket bridge) to watch and steer the "
                "uBot-5.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "console_node = ubot5_console.console_node:main",
        ],
    },
)
