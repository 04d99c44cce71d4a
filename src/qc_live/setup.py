from setuptools import find_packages, setup

package_name = 'qc_live'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md', 'layouts/quarter_car.json']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='quarter-car SIL developers',
    maintainer_email='dev@quarter-car-sil.invalid',
    description='Live view of a quarter-car SIL node set over the Foxglove WebSocket protocol.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'live = qc_live.executables:live',
        ],
    },
)
