"""``python -m sanm_bringup.long_runs``: the command; the code is :mod:`sanm_bringup.sweeps.long_runs`."""
import sys

from sanm_bringup.sweeps.long_runs import main, parser  # noqa: F401

if __name__ == "__main__":
    sys.exit(main())
