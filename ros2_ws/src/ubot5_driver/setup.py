from glob import glob

from setuptools import find_packages, setup

package_name = "ubot5_driver"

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
    description="uBot-5 motor interface and arm controllers.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "posture_player = ubot5_driver.posture_player:main",
            "motor_interface_node = ubot5_driver.motor_interface_node:main",
            "compliance_controller_node = ubot5_driver.compliance_controller_node:main",
        ],
    },
)
