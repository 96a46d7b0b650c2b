"""``python -m redundancy`` is the ``redundancy`` command."""

import sys

from .cli import main

sys.exit(main())
