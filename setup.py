"""ament_python build of klwind_ros.

Executables are added here only once their program does its real job.
"""
from glob import glob

from setuptools import find_packages, setup

package_name = 'klwind_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'bench']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        # the shipped demonstrations: the default model is trained from them
        ('share/' + package_name + '/bags', ['bags/demos.json', 'bags/README.md']),
    ] + [('share/' + package_name + '/' + d, glob(d + '/*'))
         for d in sorted(glob('bags/demo_*'))],
    install_requires=['setuptools', 'numpy', 'scipy', 'pyyaml', 'pin', 'example-robot-data',
                      'mcap', 'rosbags', 'matplotlib', 'mujoco', 'numba', 'dask', 'distributed'],
    extras_require={'test': ['pytest', 'mcap-ros2-support']},
    zip_safe=True,
    maintainer='klwind_ros developers',
    maintainer_email='klwind@example.com',
    description='KL control for rubber band winding with a dual-arm Baxter (ROS 2 Jazzy).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'mock_baxter = klwind_ros.mock_baxter:main',
            'recorder = klwind_ros.recorder:main',
            'bag_tool = klwind_ros.bag_tool:main',
            'trainer = klwind_ros.trainer:main',
            'planner = klwind_ros.planner:main',
            'preflight = klwind_ros.preflight:main',
            'band_estimator = klwind_ros.band_estimator:main',
        ],
    },
)
