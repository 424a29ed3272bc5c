from setuptools import find_packages, setup

package_name = "kb_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "kb_run = kb_bringup.run:main",
            "ros2run = kb_bringup.ros2run:main",
            "kb_bag_recover = kb_bringup.bag_recover:main",
            "kb_composed = kb_bringup.composed:main",
        ],
    },
)
