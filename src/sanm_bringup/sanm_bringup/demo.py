"""``python -m sanm_bringup.demo``: the command; the code is :mod:`sanm_bringup.orchestration.demo`."""
import sys

from sanm_bringup.orchestration.demo import main, parser  # noqa: F401

if __name__ == "__main__":
    sys.exit(main())
