from setuptools import find_packages, setup

package_name = 'crowdbridge_protocol'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['fastdds_profile.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    python_requires='>=3.11',
    zip_safe=False,
    maintainer='crowdbridge developers',
    description='The co-simulation wire contract: topics, QoS, CDR codecs, parameter tables.',
    license='Apache-2.0',
)
