"""``python -m sanm_bringup.run``: the command; the code is :mod:`sanm_bringup.orchestration.run`."""
import sys

from sanm_bringup.orchestration.run import main, parser  # noqa: F401

if __name__ == "__main__":
    sys.exit(main())
