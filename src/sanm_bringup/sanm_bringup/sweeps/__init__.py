"""Many ROS-free runs of the loop and what they make: robustness sweeps (the definition
:mod:`.sweep_def`, the Dask runner :mod:`.sweep`, the maps :mod:`.sweep_report`) and the
600 s long runs (:mod:`.long_runs`). Imports :mod:`sanm_bringup.analysis`,
:mod:`sanm_bringup.bags` (``recording.git_revision``) and :mod:`sanm_bringup.common`."""
