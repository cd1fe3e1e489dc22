"""``python -m quadtraj.cli``: the ``quadtraj`` command."""

import sys

from .app import main

sys.exit(main())
