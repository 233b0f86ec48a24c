"""``python -m gait_env`` is the ``gait-env`` command."""

import sys

from gait_env.cli import main

sys.exit(main())
