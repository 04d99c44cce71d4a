from glob import glob

from setuptools import find_packages, setup

package_name = 'qc_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='quarter-car SIL developers',
    maintainer_email='dev@quarter-car-sil.invalid',
    description='The main job (sil), the paper study (study), launch and parameter files.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sil = qc_bringup.executables:sil',
            'study = qc_bringup.executables:study',
        ],
    },
)
