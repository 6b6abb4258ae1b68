"""``python -m raylab ...`` is the ``raylab`` command (:mod:`raylab.cli`)."""
import sys

from raylab.cli import main

if __name__ == "__main__":
    sys.exit(main())
