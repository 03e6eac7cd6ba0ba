"""``python -m ros2lite ...`` is the ``ros2`` command (scripts/bin/ros2 runs it)."""

import sys

from ros2lite.cli import main

if __name__ == '__main__':
    sys.exit(main())
