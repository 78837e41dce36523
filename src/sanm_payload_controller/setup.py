from setuptools import find_packages, setup

package_name = "sanm_payload_controller"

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
    description="Ground-station control chain: payload wrench + SANM, tension planner and cable control, per-quadrotor geometric attitude control.",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "payload_controller = sanm_payload_controller.payload_controller_node:main",
        "cable_controller = sanm_payload_controller.cable_controller_node:main",
        "attitude_controller = sanm_payload_controller.attitude_controller_node:main",
    ]},
)
