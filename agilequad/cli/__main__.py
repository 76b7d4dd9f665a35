"""``python -m agilequad.cli``: the same as the ``agilequad`` command."""

import sys

from agilequad.cli.app import main

sys.exit(main())
