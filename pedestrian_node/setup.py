from setuptools import find_packages, setup

package_name = 'pedestrian_node'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={'pedestrian_node.gait': ['gaits/*.json']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    python_requires='>=3.11',
    zip_safe=True,
    maintainer='crowdbridge developers',
    description='Walker models and the pedestrian host node.',
    license='Apache-2.0',
    entry_points={'console_scripts': ['pedestrian_node = pedestrian_node.host:main']},
)
