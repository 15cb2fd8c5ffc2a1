from glob import glob

from setuptools import find_packages, setup

package_name = "coman_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
        # config -> ../../config (a link in git): data files relative to the package, so a colcon
        # --symlink-install links them from its build folder, not from ../../config (outside every build folder)
        ('share/' + package_name + '/config', sorted(glob('config/*'))),
    ],
    install_requires=["setuptools", "numpy", 'matplotlib', 'pyyaml'],
    zip_safe=False,
    maintainer="COMAN WBC developers",
    maintainer_email="coman-wbc@example.org",
    description="Bringup of the COMAN graph: the coman command, launch files, scenarios, reports.",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            'coman = coman_bringup.cli:main',
            'teleop_node = coman_bringup.teleop_node:main',
            'ik_supervisor = coman_bringup.ik_supervisor:main',
        ],
    },
)
