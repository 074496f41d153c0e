# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Build the package with colcon as on a ROS install, and start what ``ros2 run`` would start.

The test copies the repository's files into a temporary workspace, runs ``colcon build``, and
checks that every console script lands in ``install/hexapod_compliance/lib/hexapod_compliance/``,
starts with ``--help``, and finds its data files through the ament index.
"""

import configparser
import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

pytestmark = pytest.mark.graph

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = 'hexapod_compliance'
IGNORED = shutil.ignore_patterns('.venv', '.git', 'build', 'install', 'log', '__pycache__',
                                 '*.egg-info', '.pytest_cache', '.hypothesis', 'results')


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    root = tmp_path_factory.mktemp('colcon_ws')
    shutil.copytree(ROOT, root / 'src' / PACKAGE, ignore=IGNORED)
    colcon = Path(sys.executable).with_name('colcon')
    result = subprocess.run([str(colcon), 'build', '--event-handlers', 'console_direct-'],
                            cwd=root, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    return root


def installed_environment(workspace):
    """Return what ``source install/setup.bash`` sets, with the message wheels' prefix added."""
    prefix = workspace / 'install' / PACKAGE
    site = prefix / 'lib' / f'python{sys.version_info.major}.{sys.version_info.minor}' / \
        'site-packages'
    environment = dict(os.environ)
    environment['PYTHONPATH'] = os.pathsep.join([str(site), environment.get('PYTHONPATH', '')])
    environment['AMENT_PREFIX_PATH'] = os.pathsep.join([str(prefix), sys.prefix])
    return environment, site


def console_scripts(workspace):
    _, site = installed_environment(workspace)
    (egg_info,) = site.glob(f'{PACKAGE}-*.egg-info')
    entry_points = configparser.ConfigParser()
    entry_points.read(egg_info / 'entry_points.txt')
    return sorted(entry_points['console_scripts'])


@pytest.mark.slow
def test_every_console_script_is_installed_where_ros2_run_looks(workspace):
    scripts = console_scripts(workspace)
    assert 'hexapod-compliance' in scripts
    lib = workspace / 'install' / PACKAGE / 'lib' / PACKAGE
    for name in scripts:
        assert (lib / name).is_file() and os.access(lib / name, os.X_OK), name


@pytest.mark.slow
def test_every_installed_script_starts(workspace):
    environment, _ = installed_environment(workspace)
    lib = workspace / 'install' / PACKAGE / 'lib' / PACKAGE
    for name in console_scripts(workspace):
        result = subprocess.run([str(lib / name), '--help'], env=environment, cwd=workspace,
                                capture_output=True, text=True, timeout=120)
        assert result.returncode == 0, result.stderr
        assert 'usage' in result.stdout.lower()


@pytest.mark.slow
def test_installed_package_finds_its_data_through_the_ament_index(workspace):
    environment, site = installed_environment(workspace)
    probe = ('import hexapod_compliance.resources as r; '
             'print(r.__file__); print(r.resource_path("config/rig_sand.yaml")); '
             'print(r.resource_path("urdf/leg.urdf"))')
    result = subprocess.run([sys.executable, '-c', probe], env=environment, cwd=workspace,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    module, config, urdf = result.stdout.split()
    share = workspace / 'install' / PACKAGE / 'share' / PACKAGE
    assert Path(module).is_relative_to(site)
    assert Path(config) == share / 'config' / 'rig_sand.yaml'
    assert Path(urdf) == share / 'urdf' / 'leg.urdf'
    assert (share / 'package.xml').is_file()
    index = workspace / 'install' / PACKAGE / 'share' / 'ament_index' / 'resource_index'
    assert (index / 'packages' / PACKAGE).is_file()
