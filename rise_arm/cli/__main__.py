"""``python -m rise_arm.cli``."""

import sys

from . import main

sys.exit(main())
