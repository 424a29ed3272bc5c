from setuptools import find_packages, setup

package_name = "kb_experiments"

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
            "kb_demo = kb_experiments.demo:main",
            "kb_bench = kb_experiments.bench:main",
            "kb_bench_batch = kb_experiments.bench_batch:main",
            "kb_bench_realtime = kb_experiments.bench_realtime:main",
            "kb_ablation = kb_experiments.ablation:main",
            "kb_sweep = kb_experiments.sweep:main",
            "kb_sweep_summary = kb_experiments.sweep_summary:main",
        ],
    },
)
