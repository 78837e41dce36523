from setuptools import find_packages, setup

package_name = "sanm_common"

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
    description="Shared pure-Python pieces: SO(3) algebra, scenario config loading, reference trajectories, message conversions.",
    license="Apache-2.0",
    entry_points={"console_scripts": [

    ]},
)
