"""Test set-up: ROS environment hygiene for any test that starts ROS, and hypothesis limits."""
import os
import tempfile

from hypothesis import settings

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='trc-ros-log-'))

settings.register_profile('trc', max_examples=25, deadline=None)
settings.load_profile('trc')
