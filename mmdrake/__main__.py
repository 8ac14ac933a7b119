"""`python -m mmdrake`: the same command line as `mmdrake`."""

import sys

from mmdrake.tools.cli import main

if __name__ == "__main__":
    sys.exit(main())
