# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Every Python file carries the same copyright and licence header (Apache-2.0, as
package.xml and LICENSE)."""

import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
HEADER = '# Copyright 2026 axis_drive_ros developers\n# SPDX-License-Identifier: Apache-2.0\n'


def test_every_python_file_has_the_header():
    files = subprocess.run(['git', 'ls-files', '-co', '--exclude-standard', '*.py'], cwd=REPO,
                           capture_output=True, text=True, check=True).stdout.split()
    assert files
    missing = [f for f in files if not (REPO / f).read_text().startswith(HEADER)]
    assert not missing, missing


def test_licence_is_the_one_declared():
    assert ET.parse(REPO / 'package.xml').getroot().findtext('license') == 'Apache-2.0'
    text = (REPO / 'LICENSE').read_text()
    assert 'Apache License' in text and 'Version 2.0, January 2004' in text
    assert "license='Apache-2.0'" in (REPO / 'setup.py').read_text()
