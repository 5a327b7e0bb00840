from setuptools import find_packages, setup

package_name = 'tendon_controller'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    package_data={package_name: ['models/*.xml', 'models/*.yaml']},
    include_package_data=True,
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Tendon finger maintainers',
    maintainer_email='maintainers@tendon-finger.dev',
    description='Tendon position controller (Eq. 18) and its rclpy node.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'tendon_controller = tendon_controller.node:main',
        ],
    },
)
