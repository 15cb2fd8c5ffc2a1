
from setuptools import find_packages, setup

package_name = "coman_sim_bridge"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=["setuptools", "numpy", "mujoco==4.0.1", "imageio", "imageio-ffmpeg"],
    zip_safe=False,
    maintainer="COMAN WBC developers",
    maintainer_email="coman-wbc@example.org",
    description="MuJoCo simulation of COMAN standing in for the hardware: joint states, IMU, F/T, limb torque commands.",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            'sim_bridge_node = coman_sim_bridge.sim_bridge_node:main',
        ],
    },
)
