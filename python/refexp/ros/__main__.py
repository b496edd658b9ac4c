"""``python -m refexp.ros [--ros-args ...]``: the node."""

import sys

from .node import main

sys.exit(main(sys.argv))
