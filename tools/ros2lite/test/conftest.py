"""Make the ros2lite package importable and the venv's ROS prefix known to the tests."""

import os
import sys
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
if str(PACKAGE_ROOT) not in sys.path:
    sys.path.insert(0, str(PACKAGE_ROOT))

# The ROS 2 wheels make the venv a ROS prefix; scripts/env.sh normally exports this.
if not os.environ.get('AMENT_PREFIX_PATH') and (
        Path(sys.prefix) / 'share' / 'ament_index' / 'resource_index').is_dir():
    os.environ['AMENT_PREFIX_PATH'] = sys.prefix
