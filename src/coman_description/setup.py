from glob import glob

from setuptools import find_packages, setup

package_name = "coman_description"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/urdf', glob('urdf/*.urdf')),
        ('share/' + package_name + '/srdf', glob('srdf/*.srdf')),
    ],
    install_requires=["setuptools", "numpy", 'pin'],
    zip_safe=False,
    maintainer="COMAN WBC developers",
    maintainer_email="coman-wbc@example.org",
    description="COMAN URDF/SRDF (the single source of truth) and the Python module that reads them.",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
        ],
    },
)
