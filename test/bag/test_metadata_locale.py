# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""metadata.yaml is UTF-8 whatever the locale: a bag closed with a non-ASCII end reason under
the C locale (no UTF-8 mode nor coercion) reads back as written."""

import yaml
from conftest import python_under_c_locale

CODE = """
import sys
from axis_drive_ros.bag.definitions import bag_topics
from axis_drive_ros.bag.writer import BagWriter
BagWriter(sys.argv[1], bag_topics('/x_axis'), 1_000_000, 10).close('stopped: 5 \\u00b5m off')
"""


def test_a_non_ascii_end_reason_is_written_as_utf8_under_the_c_locale(tmp_path):
    status, _, err = python_under_c_locale(CODE, str(tmp_path / 'bag'))
    assert status == 0, err
    text = (tmp_path / 'bag' / 'metadata.yaml').read_text(encoding='utf-8')
    info = yaml.safe_load(text)['rosbag2_bagfile_information']
    assert info['custom_data']['axis_drive_ros.end'] == 'stopped: 5 \u00b5m off'
