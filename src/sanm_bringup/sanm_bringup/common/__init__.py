"""What every room of sanm_bringup shares, and nothing else: the command line
(:mod:`.cli`: the checked argument parser, one line instead of a traceback) and the
run's parameter files (:mod:`.scenarios`: where scenario files live and how
base -> scenario -> overlay are layered; :mod:`.team_scenarios`: the team files) and the
figures' style, labels and three formats (:mod:`.figures`: the report's and the sweep maps').
Imports no other room."""
