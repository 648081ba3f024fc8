from setuptools import find_packages, setup

package_name = "riser_msgs_py"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={package_name: ["fastdds_profile.xml"]},  # the Fast DDS profile dds_profile.py names
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="riser-twin maintainers",
    maintainer_email="riser-twin@example.com",
    description="Interface contract (topics, QoS, units) of the vessel-riser digital twin",
    license="Apache-2.0",
)
