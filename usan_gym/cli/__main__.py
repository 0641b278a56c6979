"""``python -m usan_gym.cli``: the ``usan-gym`` command without the console script."""

import sys

from usan_gym.cli import main

sys.exit(main())
