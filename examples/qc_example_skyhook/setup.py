from setuptools import find_packages, setup

package_name = 'qc_example_skyhook'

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
    description='An example of a controller of your own in the quarter-car SIL loop: a '
                'semi-active skyhook, tunable by the tuner.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'skyhook = qc_example_skyhook.skyhook_node:main',
        ],
    },
)
