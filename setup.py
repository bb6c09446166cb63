"""ament_python packaging of trc_monitor (works with plain pip as well as colcon)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'trc_monitor'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', sorted(glob('config/*.yaml'))),
        (f'share/{PACKAGE}/config/studies', sorted(glob('config/studies/*.yaml'))),
    ],
    install_requires=['setuptools', 'numpy', 'scipy', 'numba', 'pyyaml', 'rosbags', 'mcap',
                      'mcap-ros2-support', 'lz4',
                      'backports.zstd; python_version < "3.14"', 'matplotlib',
                      'dask[distributed]', 'pyarrow'],
    zip_safe=True,
    maintainer='trc_monitor maintainers',
    maintainer_email='maintainers@trc-monitor.invalid',
    description='Train ride comfort on slab track: measurement, prediction and ROS 2 nodes.',
    license='Apache-2.0',
    python_requires='>=3.11',
    entry_points={
        'console_scripts': [
            'trc = trc_monitor.cli:main',
            'comfort_monitor = trc_monitor.ros.comfort_monitor:main',
            'managed_comfort_monitor = trc_monitor.ros.managed_monitor:main',
            'trc_launch = trc_monitor.ros.launch:main',
            'interaction_sim = trc_monitor.ros.interaction_sim:main',
        ],
    },
)
