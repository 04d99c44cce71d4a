from setuptools import find_packages, setup

package_name = 'qc_analysis'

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
        'Analysis of recorded runs: ITSE, response and ride metrics (ISO 2631-1), recorded '
        'episodes, the report executable, the paper study document.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'report = qc_analysis.executables:report',
        ],
    },
)
