"""``python -m explorer [--model PATH] [--host H] [--port P] ...``: see :mod:`explorer.cli`."""

import sys

from explorer.cli import main

if __name__ == "__main__":
    sys.exit(main())
