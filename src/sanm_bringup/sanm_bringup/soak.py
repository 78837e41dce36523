"""``python -m sanm_bringup.soak``: the command; the code is :mod:`sanm_bringup.orchestration.soak`."""
import sys

from sanm_bringup.orchestration.soak import main, parser  # noqa: F401

if __name__ == "__main__":
    sys.exit(main())
