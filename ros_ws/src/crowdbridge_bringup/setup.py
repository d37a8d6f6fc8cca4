from glob import glob

from setuptools import find_packages, setup

package_name = 'crowdbridge_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['scenarios/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/scenarios', glob('crowdbridge_bringup/scenarios/*.yaml')),
    ],
    install_requires=['setuptools'],
    python_requires='>=3.11',
    zip_safe=True,
    maintainer='crowdbridge developers',
    description='crowdbridge command, MCAP recorder, scenarios and analysis.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'crowdbridge = crowdbridge_bringup.cli:main',
        'crowd_recorder = crowdbridge_bringup.recorder:main',
        'crowd_live = crowdbridge_bringup.live:main',
    ]},
)
