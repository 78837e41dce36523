"""Recording and the bag tools: the bag of one run without ROS (:mod:`.fast_bag`,
:mod:`.recording`, :mod:`.bag_session`), the recorder node (:mod:`.recorder_node`),
reading (:mod:`.bagio`), repair (:mod:`.reindex`), the report (:mod:`.report`) and
``bag info|play|report|reindex`` (:mod:`.bag_cli`). Imports :mod:`sanm_bringup.analysis`
(the report's metrics) and :mod:`sanm_bringup.common`."""
