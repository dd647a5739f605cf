from setuptools import find_packages, setup

package_name = 'nsb_controller'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='auv-fleet developers',
    maintainer_email='auv-fleet@example.com',
    description='Central second-order null-space-based behavioral supervisor for AUV formation path following.',
    license='Apache-2.0',
    # setuptools >= 79 ignores tests_require; extras_require works everywhere.
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'nsb_supervisor = nsb_controller.supervisor_node:main',
            'nsb_topside_supervisor = nsb_controller.topside_node:main',
        ],
    },
)
