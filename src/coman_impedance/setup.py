
from setuptools import find_packages, setup

package_name = "coman_impedance"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # config -> ../../config (a link in git); impedance.yaml: the gains impedance_node starts with when no
        # parameters file gives them (ros2 run coman_impedance impedance_node --ros-args -p limb:=left_arm)
        ('share/' + package_name + '/config', ['config/impedance.yaml', 'config/impedance_profiles.yaml']),
    ],
    install_requires=["setuptools", "numpy", 'pin', 'pyyaml', 'scipy'],
    zip_safe=False,
    maintainer="COMAN WBC developers",
    maintainer_email="coman-wbc@example.org",
    description="Decentralized joint impedance, one process per limb: tau = Kq (q_d - q) - Kd qdot + g(q).",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            'impedance_node = coman_impedance.impedance_node:main',
            'impedance_limbs = coman_impedance.host:main',
            'cartesian_stiffness_node = coman_impedance.cartesian_stiffness_node:main',
        ],
    },
)
