# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
package.xml and the URDFs are well-formed XML, and package.xml is a valid format-3 manifest.

ament_xmllint validates against the schema it downloads, which this network does not allow;
catkin_pkg (what colcon and rosdep read manifests with) checks the format-3 rules instead.
"""

from pathlib import Path
import xml.etree.ElementTree as ElementTree

from catkin_pkg.package import parse_package
import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.linter
@pytest.mark.xmllint
@pytest.mark.parametrize('path', [ROOT / 'package.xml', *sorted((ROOT / 'urdf').glob('*.urdf'))],
                         ids=lambda p: p.name)
def test_well_formed(path):
    ElementTree.parse(path)


@pytest.mark.linter
@pytest.mark.xmllint
def test_package_manifest():
    package = parse_package(ROOT / 'package.xml', warnings=(warnings := []))
    package.validate()
    assert package.package_format == 3
    assert package.get_build_type() == 'ament_python'
    assert not warnings, warnings
    names = {dependency.name for dependency in package.exec_depends}
    assert {'rclpy', 'sensor_msgs', 'geometry_msgs', 'python3-numpy', 'python3-scipy',
            'python3-can', 'python3-pybullet'} <= names
