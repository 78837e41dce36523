from setuptools import find_packages, setup

package_name = "cable_sim"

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
    description="Plant simulator: true coupled dynamics of a rigid payload, n taut cables and n quadrotors, with the paper's disturbances.",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "cable_sim_node = cable_sim.plant_node:main",
    ]},
)
