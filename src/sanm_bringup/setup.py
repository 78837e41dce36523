from setuptools import find_packages, setup

package_name = "sanm_bringup"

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
    maintainer="sanm-transport developers",
    maintainer_email="dev@sanm-transport.invalid",
    description="Running the graph: recorder to MCAP bags, bag tools (info, play, report), the demo of comparison groups A-F.",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "recorder = sanm_bringup.bags.recorder_node:main",
        "container = sanm_bringup.orchestration.container:main",
        "bag = sanm_bringup.bags.bag_cli:main",
        "run = sanm_bringup.orchestration.run:main",
        "demo = sanm_bringup.orchestration.demo:main",
        "sweep = sanm_bringup.sweeps.sweep:main",
        "long_runs = sanm_bringup.sweeps.long_runs:main",
        "live_view = sanm_bringup.live.live_view_node:main",
    ]},
)
