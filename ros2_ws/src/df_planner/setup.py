from glob import glob

from setuptools import find_packages, setup

package_name = "df_planner"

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
    maintainer="df-stack",
    maintainer_email="dev@df-stack.invalid",
    description="Gait schedule and local footstep planner over beam traversability maps.",
    license="BSD-3-Clause",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "planner_node = df_planner.planner_node:main",
            "df_planner_bench = df_planner.bench:main"
        ],
    },
)
