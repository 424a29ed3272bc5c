from setuptools import find_packages, setup

package_name = "kb_tissue_sim"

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
            "d2m2_plant = kb_tissue_sim.plant_node:main",
            "tissue_sim = kb_tissue_sim.tissue_node:main",
            "driver_emulator = kb_tissue_sim.driver_emulator:main",
        ],
    },
)
