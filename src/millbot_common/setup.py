"""ament_python package millbot_common: metadata, data files and entry points are in setup.cfg."""

from setuptools import setup

setup()
