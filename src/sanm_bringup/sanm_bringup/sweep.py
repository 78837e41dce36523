"""``python -m sanm_bringup.sweep``: the command; the code is :mod:`sanm_bringup.sweeps.sweep`."""
import sys

from sanm_bringup.sweeps.sweep import main, parser  # noqa: F401

if __name__ == "__main__":
    sys.exit(main())
