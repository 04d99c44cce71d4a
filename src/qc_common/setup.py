from setuptools import find_packages, setup

package_name = 'qc_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
        ('share/' + package_name + '/config', ['config/fastdds.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='quarter-car SIL developers',
    maintainer_email='dev@quarter-car-sil.invalid',
    description=(
        'Shared plumbing for the quarter-car SIL nodes: JointState wire '
        'codec, lock-step spinning, episode messages, QoS and environment checks.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
