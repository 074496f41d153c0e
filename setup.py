# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""ament_python build of hexapod_compliance (colcon build; pip install -e . for development)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'hexapod_compliance'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml') + glob('config/*.xml')),
        (f'share/{PACKAGE}/urdf', glob('urdf/*.urdf')),
        (f'share/{PACKAGE}/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='hexapod_compliance maintainers',
    maintainer_email='maintainers@hexapod-compliance.invalid',
    description='Fuzzy-adaptive compliance control for a hexapod and its two-leg test rig.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'hexapod-compliance = hexapod_compliance.cli:main',
            'leg_driver = hexapod_compliance.nodes.leg_driver:main',
            'sim_hardware = hexapod_compliance.nodes.sim_hardware:main',
            'force_filter = hexapod_compliance.nodes.force_filter:main',
            'impedance_controller = hexapod_compliance.nodes.impedance_controller:main',
            'gait_generator = hexapod_compliance.nodes.gait_generator:main',
            'body_accommodation = hexapod_compliance.nodes.body_accommodation:main',
            'diagnostics_monitor = hexapod_compliance.nodes.diagnostics_monitor:main',
            'bag_recorder = hexapod_compliance.nodes.bag_recorder:main',
            'bag_player = hexapod_compliance.nodes.bag_player:main',
            'insertion_teleop = hexapod_compliance.nodes.insertion_teleop:main',
            'container = hexapod_compliance.nodes.container:main',
        ],
    },
)
