from setuptools import find_packages, setup

package_name = "kb_force_control"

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
            "force_filter = kb_force_control.filter_node:main",
            "force_reference = kb_force_control.reference_node:main",
            "adaptive_force_controller = kb_force_control.controller_node:main",
            "kb_controller_side = kb_force_control.controller_side:main",
        ],
    },
)
