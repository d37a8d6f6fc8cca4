from setuptools import find_packages, setup

package_name = 'bridge_node'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    python_requires='>=3.11',
    zip_safe=True,
    maintainer='crowdbridge developers',
    description='Deck dynamics and the lockstep co-simulation master (/bridge).',
    license='Apache-2.0',
    entry_points={'console_scripts': ['bridge_node = bridge_node.node:main']},
)
