"""``python -m agilequad.cli``: the same as the ``agilequad`` command."""

import sys

from agilequad.cli.main import main

sys.exit(main())
