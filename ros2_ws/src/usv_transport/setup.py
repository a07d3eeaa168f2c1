from setuptools import find_packages, setup

package_name = "usv_transport"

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
    maintainer="usv-formation maintainers",
    maintainer_email="maintainers@usv-formation.dev",
    description="The USV formation system's ROS plumbing: CDR codec, message conversions, QoS, node helpers.",
    license="Apache-2.0",
)
