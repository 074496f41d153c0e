# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Every source file carries the copyright and license header (ament_copyright's check).

ament_copyright is not published as a wheel for this environment, so the check is done here:
the first lines of each Python file must name the copyright holder and the SPDX license id that
package.xml declares.
"""

from pathlib import Path
import re
import xml.etree.ElementTree as ElementTree

import pytest

ROOT = Path(__file__).resolve().parent.parent
SKIP = {'.venv', 'build', 'install', 'log', '.git'}


def python_sources():
    for path in sorted(ROOT.rglob('*.py')):
        if not SKIP.intersection(path.relative_to(ROOT).parts):
            yield path


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright():
    license_id = ElementTree.parse(ROOT / 'package.xml').getroot().findtext('license')
    pattern = re.compile(
        r'# Copyright (\d{4}) .+\n# SPDX-License-Identifier: ' + re.escape(license_id) + r'\n')
    missing = [str(path.relative_to(ROOT)) for path in python_sources()
               if not pattern.match(path.read_text(encoding='utf-8'))]
    assert not missing, 'files without the copyright header: ' + ', '.join(missing)
