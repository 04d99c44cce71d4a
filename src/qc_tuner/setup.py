from setuptools import find_packages, setup

package_name = 'qc_tuner'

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
    description=(
        'Particle-swarm tuning of the quarter-car controller gains, ITSE and ride metrics.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'tuner = qc_tuner.executables:tuner',
        ],
    },
)
