"""``python -m sanm_bringup.bag_cli``: the command; the code is :mod:`sanm_bringup.bags.bag_cli`."""
import sys

from sanm_bringup.bags.bag_cli import main, parser  # noqa: F401

if __name__ == "__main__":
    sys.exit(main())
