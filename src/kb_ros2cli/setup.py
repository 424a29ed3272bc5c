from setuptools import find_packages, setup

package_name = "kb_ros2cli"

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
            "kb_node = kb_ros2cli.verb.node:main",
            "kb_topic = kb_ros2cli.verb.topic:main",
            "kb_service = kb_ros2cli.verb.service:main",
            "kb_param = kb_ros2cli.verb.param:main",
            "kb_lifecycle = kb_ros2cli.verb.lifecycle:main",
            "kb_bag = kb_ros2cli.verb.bag:main",
        ],
    },
)
