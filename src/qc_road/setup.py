from setuptools import find_packages, setup

package_name = 'qc_road'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='quarter-car SIL developers',
    maintainer_email='dev@quarter-car-sil.invalid',
    description='Road profiles for the quarter-car SIL and the road node that publishes them.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'road = qc_road.executables:road',
        ],
    },
)
