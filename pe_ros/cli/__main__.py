"""``python -m pe_ros.cli``: the same as ``pe-ros``."""

import sys

from . import main

sys.exit(main())
