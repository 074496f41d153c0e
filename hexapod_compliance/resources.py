# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""Find the package's data files (config/, urdf/): ament index first, source tree second."""

import os
from pathlib import Path

PACKAGE = 'hexapod_compliance'
SOURCE_ROOT = Path(__file__).resolve().parent.parent


def share_directory():
    """Return the package's share directory when installed (colcon), else the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory(PACKAGE))
    except (ImportError, LookupError, OSError, ValueError):
        # Not installed through colcon (no ament index entry, or AMENT_PREFIX_PATH unset).
        return SOURCE_ROOT


def resource_path(relative):
    """
    Return the absolute path of a data file such as ``config/rig_sand.yaml``.

    Raises :class:`FileNotFoundError` naming every place that was searched.
    """
    searched = []
    for root in dict.fromkeys((share_directory(), SOURCE_ROOT)):
        candidate = root / relative
        searched.append(str(candidate))
        if candidate.exists():
            return candidate
    raise FileNotFoundError(f'{relative} not found; searched {os.pathsep.join(searched)}')


def load_parameters(relative, node_name):
    """Read the ``ros__parameters`` of ``node_name`` from a ROS 2 parameter file (dict)."""
    import yaml
    path = resource_path(relative)
    with open(path, encoding='utf-8') as stream:
        document = yaml.safe_load(stream) or {}
    for key in (node_name, f'/{node_name}', '/**'):
        section = document.get(key)
        if isinstance(section, dict) and 'ros__parameters' in section:
            return dict(section['ros__parameters'])
    raise KeyError(f'{path} has no ros__parameters for node {node_name!r}')
