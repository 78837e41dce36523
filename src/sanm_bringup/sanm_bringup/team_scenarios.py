"""``python -m sanm_bringup.team_scenarios``: the command; the code is :mod:`sanm_bringup.common.team_scenarios`."""
import sys

from sanm_bringup.common.team_scenarios import main, parser  # noqa: F401

if __name__ == "__main__":
    sys.exit(main())
