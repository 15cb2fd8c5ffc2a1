
from setuptools import find_packages, setup

package_name = "coman_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=["setuptools", "numpy", "pyyaml"],
    zip_safe=False,
    maintainer="COMAN WBC developers",
    maintainer_email="coman-wbc@example.org",
    description="Shared thin-adapter helpers for the COMAN nodes (run, parameters, JointState to and from numpy).",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
        ],
    },
)
