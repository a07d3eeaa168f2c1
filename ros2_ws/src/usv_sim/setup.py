from setuptools import find_packages, setup

package_name = "usv_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={"usv_sim.core": ["*.c"]},      # the C kernels, compiled on first use (core/native.py)
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="usv-formation maintainers",
    maintainer_email="maintainers@usv-formation.dev",
    description="3-DOF USV plant simulator (surge/sway/yaw) with disturbances and actuator limits.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "simulator = usv_sim.nodes.simulator_node:main",
        ],
    },
)
