from setuptools import find_packages, setup

package_name = "d2m2_description"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/urdf", ["d2m2_description/urdf/d2m2.urdf"]),
    ],
    install_requires=["setuptools"],
    package_data={package_name: ["urdf/*.urdf"]},
    zip_safe=True,
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
        ],
    },
)
