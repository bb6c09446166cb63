"""Python packaging of trc_monitor: the venv path (``pip install -e .``, tools/bootstrap.sh).

colcon builds the package through CMakeLists.txt (ament_cmake), which installs the same Python
package and one wrapper per ``console_scripts`` entry below into ``lib/trc_monitor/``: this list
is the one list of executables (cmake/console_scripts.py reads it).
"""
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
        (f'share/{PACKAGE}/launch', sorted(glob('launch/*.launch.*'))),
        (f'share/{PACKAGE}/bags', ['bags/README.md']),
    ] + [(f'share/{PACKAGE}/{d}', sorted(glob(f'{d}/*')))      # the sample bags (trc fleet-synth)
         for d in sorted(x.rstrip('/') for x in glob('bags/*/'))],
    install_requires=['numpy', 'scipy', 'numba', 'pyyaml', 'rosbags', 'lz4',
                      'backports.zstd; python_version < "3.14"', 'zstandard', 'matplotlib',
                      'dask[distributed]', 'pyarrow'],
    extras_require={'test': ['pytest', 'hypothesis', 'mcap', 'mcap-ros2-support', 'duckdb']},
    zip_safe=True,
    maintainer='trc_monitor maintainers',
    maintainer_email='trc-monitor@users.noreply.github.com',
    description='Train ride comfort on slab track: measurement, prediction and ROS 2 nodes.',
    license='Apache-2.0',
    python_requires='>=3.11',
    entry_points={
        'console_scripts': [
            'trc = trc_monitor.cli:console',
            'comfort_monitor = trc_monitor.ros.entry:comfort_monitor',
            'managed_comfort_monitor = trc_monitor.ros.entry:managed_comfort_monitor',
            'trc_launch = trc_monitor.ros.entry:trc_launch',
            'interaction_sim = trc_monitor.ros.entry:interaction_sim',
        ],
    },
)
