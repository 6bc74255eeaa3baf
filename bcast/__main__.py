"""``python -m bcast``: the ``bcast`` command."""
import sys

from bcast.cli import main

sys.exit(main())
