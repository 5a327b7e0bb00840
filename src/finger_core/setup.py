from setuptools import find_packages, setup

package_name = 'finger_core'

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
    description='ROS-free maths of the tendon-driven finger: kinematics (Eq. 12), coupling (Eq. 17), tendon matrix (Eqs. 3, 4, 18), configuration.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
        ],
    },
)
