"""``python -m fibredyn``: the same as the ``fibredyn`` command."""

import sys

from fibredyn.cli import main

if __name__ == "__main__":
    sys.exit(main())
