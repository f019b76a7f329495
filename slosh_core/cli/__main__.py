"""``python -m slosh_core.cli``: the ``slosh`` command."""

import sys

from . import main

sys.exit(main())
