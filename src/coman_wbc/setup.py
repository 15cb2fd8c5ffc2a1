
from setuptools import find_packages, setup

package_name = "coman_wbc"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', ['config/wbc_stack.yaml']),  # config -> ../../config (a link in git)
    ],
    install_requires=["setuptools", "numpy", 'pin', 'proxsuite', 'qpsolvers', 'daqp', 'ruckig', 'pyyaml'],
    zip_safe=False,
    maintainer="COMAN WBC developers",
    maintainer_email="coman-wbc@example.org",
    description="Whole-body stack-of-tasks IK: cascade of QPs with hard and soft priorities (ROS-free library + wbc_node).",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            'wbc_node = coman_wbc.wbc_node:main',
        ],
    },
)
