from setuptools import setup

package_name = 'robur_cdr'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='robur developers',
    maintainer_email='robur-dev@robur-project.org',
    description='Fixed-layout CDR readers of the messages on the ROBUR 1 kHz path, without rclpy.',
    license='Apache-2.0',
    entry_points={'console_scripts': []},
)
