import glob
import os

from setuptools import find_packages, setup

package_name = 'fleet_mission'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # config/ is a link to the repository's config folder: scenarios, vehicle
        # parameter sets and gain files, installed under share/fleet_mission/config.
        *[(os.path.join('share', package_name, os.path.dirname(f)), [f])
          for f in sorted(glob.glob('config/**/*.yaml', recursive=True))],
    ],
    # The Fast DDS profile of local missions (fleet_mission.processes.LOOPBACK_PROFILE).
    package_data={package_name: ['dds/*.xml']},
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='auv-fleet developers',
    maintainer_email='auv-fleet@example.com',
    description='Mission orchestration and recording for auv-fleet: fleet_mission run, the recorder, campaigns.',
    license='Apache-2.0',
    # setuptools >= 79 ignores tests_require; extras_require works everywhere.
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'fleet_mission = fleet_mission.cli:main',
            'fleet_container = fleet_mission.container:main',
        ],
    },
)
