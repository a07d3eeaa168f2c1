from setuptools import find_packages, setup

package_name = "usv_formation"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={"usv_formation.core": ["*.c"]},      # the C kernels, compiled on first use (core/native.py)
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="usv-formation maintainers",
    maintainer_email="maintainers@usv-formation.dev",
    description="DSSMC leader-follower formation control of underactuated USVs.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "simulate = usv_formation.headless:main",
            "leader = usv_formation.nodes.leader_node:main",
            "follower = usv_formation.nodes.follower_node:main",
            "followers = usv_formation.nodes.follower_node:main_group",
            "fleet = usv_formation.nodes.fleet_node:main",
            "recorder = usv_formation.nodes.recorder_node:main",
            "replay = usv_formation.nodes.replay_node:main",
            "link_relay = usv_formation.nodes.link_relay:main",
            "viewer = usv_formation.nodes.viewer_node:main",
        ],
    },
)
