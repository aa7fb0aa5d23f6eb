"""``python -m explorer [--model PATH] [--host H] [--port P]``: same as ``ssv explore``."""

import sys

from solver.cli.main import main

if __name__ == "__main__":
    sys.exit(main(["explore", *sys.argv[1:]]))
